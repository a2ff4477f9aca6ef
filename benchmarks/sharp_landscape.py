#!/usr/bin/env python
"""The paper's landscape in (v, e) with the sharp families beside the phase-field branches,
and every phase-field jump of the landscape marked physics or artefact, with the reason
(docs/bifurcation.md, "The sharp branches beside the phase-field ones").

The sharp lines are the shipped scenes sharp-prolate, -oblate, -stomatocyte and -torus (c0 =
0; models/sharp/families.py), drawn solid where their Morse index is 0 and dashed where it is
not, with their ends (fold, branch point, contact, limit shape). The phase-field points are
those of the natural Fig. 6 sweep's branch files (``vesicle sweep --config paper-fig6``),
at their own (reduced_volume, reduced_energy): the pairing the raw e belongs to
(docs/sharp.md, "Which v goes with which e").

The jumps are the rows of docs/bifurcation.md's "Jump by jump" table (the arclength run's
jumps with the natural driver's jump of the same scene beside them, and the natural jumps
the arclength run did not reach). Where the natural sweep has the jump, both of its states
are sharpened (analysis/sharp_counterpart.py) and the narrowest constriction of the state
before it is measured (classify.resolution); ``judge`` turns that into the mark. An
arclength-only jump (its states are not in the natural files) is judged by its v and shapes.

    vesicle sweep --config configs/paper-fig6.yaml --workers 2 --out runs/paper-fig6
    python benchmarks/sharp_landscape.py --runs runs/paper-fig6 --doc
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from doctable import markdown_table, run_header, write_block  # noqa: E402

DOC = REPO / "docs" / "bifurcation.md"
IMAGE = REPO / "docs" / "img" / "sharp-landscape.png"
FAMILIES = {"prolate": "tab:blue", "oblate": "tab:orange", "stomatocyte": "tab:green",
            "torus": "tab:red"}
RESOLVED_EPS = 4.0  # classify.RESOLVED_WIDTH: a constriction thinner than this is not resolved
GRID_PHASE = 1e-4
"""Relative scatter of e at h/eps = 2/3 that no smooth term follows (analysis.sharp.
grid_phase_noise): a jump whose energy changes by less is within the grid's noise."""
MATCH = 0.05  # a natural jump within this in beta of a table row is that row's jump


def sharp_v(alpha: float, beta: float) -> float:
    return 6.0 * math.sqrt(math.pi) * alpha / beta ** 1.5


# ---------------------------------------------------------------------- the sharp lines
def sharp_lines() -> dict[str, dict]:
    from vesicle.models.sharp.families import family_branch

    lines = {}
    for name in FAMILIES:
        branch = family_branch(name)
        lines[name] = {"v": branch.column("reduced_volume"), "e": branch.column("reduced_energy"),
                       "index": branch.column("morse_index"), "labels": list(branch.column("label"))}
    return lines


def family_end(name: str, label: str) -> float | None:
    """The v of the first point of family ``name`` labelled ``label`` (fold, limit, ...)."""
    from vesicle.models.sharp.families import family_branch

    rows = family_branch(name).labelled(label)
    return float(rows[0]["reduced_volume"]) if rows else None


# -------------------------------------------------------------------------- the jumps
def table_rows(doc: Path = DOC) -> list[dict]:
    """The rows of the generated "Jump by jump" table of docs/bifurcation.md."""
    text = doc.read_text()
    block = text[text.index("<!-- generated:bifurcation-jumps -->"):
                 text.index("<!-- /generated:bifurcation-jumps -->")]
    rows = []
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6 or cells[0] in ("branch", "---"):
            continue
        branch, beta, source, shapes, energies, natural = cells
        if source == "no jump":  # a natural jump the arclength run did not reach
            natural, shapes = shapes, re.sub(r"^\(natural: (.*) at .*$", r"\1", shapes)
        row = {"scene": branch, "beta": float(beta) if beta else math.nan, "from": source,
               "shapes": shapes, "W": energies, "natural": natural}
        found = re.search(r"at (\d+\.\d+)", natural)
        row["natural_beta"] = float(found.group(1)) if found else math.nan
        rows.append(row)
    return rows


def natural_jump(folder: Path, row: dict):
    """The natural sweep's jump of ``row`` (its branch and record), or None."""
    from vesicle.io.branch_reader import read_branch

    path = folder / f"{row['scene']}.h5"
    if not path.exists():
        return None
    branch = read_branch(path)
    target = row["natural_beta"] if math.isfinite(row["natural_beta"]) else row["beta"]
    best = None
    for record in branch.jump_records():  # a jump, or a change the natural driver found continuous
        gap = abs(record["beta_before"] - target)
        if gap < MATCH and (best is None or gap < best[0]):
            best = (gap, record)
    return None if best is None else (branch, best[1])


def sharpened(branch, index: int) -> dict:
    from vesicle.analysis.sharp_counterpart import sharpen_point
    from vesicle.models.phasefield.grid import unfold
    from vesicle.shapes.classify import resolution

    result = sharpen_point(branch, index)
    res = resolution(*unfold(branch.grid, branch.phi(index)), branch.scene.model.eps)
    return {**result.record(), "width_eps": res.width_eps,
            "thin": res.narrowest.phase if res.narrowest else "",
            "shape": str(branch.points["shape"][index]),
            "raw_e": float(branch.points["reduced_energy"][index])}


def examine(folder: Path, row: dict) -> dict:
    """A table row with, where the natural sweep has its jump, both states sharpened; for an
    arclength-only jump, the natural branch's nearest point of the same shape (within MATCH
    in beta) stands in for the state before it (``proxy``)."""
    out = dict(row)
    beta = row["beta"] if math.isfinite(row["beta"]) else row["natural_beta"]
    out["v"] = sharp_v(1.1, beta)  # the paper's scenes all have alpha = 1.1
    found = natural_jump(folder, row)
    if found is not None:
        branch, record = found
        out.update(beta_natural=record["beta_before"], W_before=record["W_before"],
                   W_after=record["W_after"],
                   v=sharp_v(float(branch.scene.model.alpha), record["beta_before"]),
                   before=sharpened(branch, int(record["point_before"])),
                   after=sharpened(branch, int(record["point_after"])))
        for side in ("before", "after"):
            out[side + "_v_pf"] = float(branch.points["reduced_volume"][int(record[f"point_{side}"])])
        return out
    proxy = _nearest_of_shape(folder, row, beta)
    if proxy is not None:
        branch, index = proxy
        energies = [float(w) for w in re.findall(r"\d+\.\d+", row["W"])]
        out.update(proxy_beta=float(branch.points["beta"][index]), before=sharpened(branch, index),
                   W_before=energies[0] if energies else math.nan,
                   W_after=energies[-1] if energies else math.nan)
    return out


def _nearest_of_shape(folder: Path, row: dict, beta: float):
    from vesicle.io.branch_reader import read_branch

    path = folder / f"{row['scene']}.h5"
    if not path.exists() or not math.isfinite(beta):
        return None
    branch = read_branch(path)
    shape = row["shapes"].split(" -> ")[0].strip()
    best = None
    for index, (b, name) in enumerate(zip(branch.points["beta"], branch.points["shape"])):
        if str(name) == shape and abs(b - beta) < MATCH and (best is None or abs(b - beta) < best[0]):
            best = (abs(b - beta), index)
    return None if best is None else (branch, best[1])


def family_of(shape: str, genus: int | None) -> str:
    if genus == 1 or shape in ("torus", "bangle"):
        return "torus"
    return {"cherry": "stomatocyte", "round-pot": "stomatocyte", "gourd": "prolate",
            "pancake": "oblate", "dimpled-disc": "oblate", "ball": "oblate"}.get(shape, "")


def judge(jump: dict) -> tuple[str, str]:
    """("physics" | "artefact" | "not judged", the reason) of one jump (see the module's
    text): past the sphere (v > 1) no sharp vesicle exists; a stable sharp counterpart of the
    state before means the sharp model stays on that branch (artefact); an unstable one, or a
    sharp fold passed on the way to it, means the sharp model leaves it too (physics); no
    counterpart for the topology is an artefact when a constriction is under the resolution
    or the step in W is within the grid's noise."""
    v = jump["v"]
    if v > 1.0:
        return "artefact", (f"v = {v:.4f} > 1: the prescribed area is below the sphere's, so no "
                            "sharp vesicle exists there")
    before = jump.get("before")
    if before is None:
        return _by_shapes(jump)
    thin = "neck or wall" if before["thin"] == "body" else "gap, mouth or hole"
    width = (f"its narrowest {thin} is {before['width_eps']:.1f} eps"
             if math.isfinite(before["width_eps"]) else "it has no constriction")
    family = family_of(before["shape"], before["genus"])
    if "proxy_beta" in jump:
        width += f" (judged on the natural branch's {before['shape']} at beta {jump['proxy_beta']:.4f})"
    if before["found"]:
        if before["morse_index"] == 0:
            return "artefact", (f"the sharp counterpart ({'genus 1' if before['genus'] else family}, "
                                f"e {before['reduced_energy']:.4f}) is stable here (index 0): the "
                                f"sharp model does not leave this branch at v = {v:.4f}; {width}")
        return "physics", (f"the sharp counterpart is unstable here too (index "
                           f"{before['morse_index']}); {width}")
    reason = before["reason"]
    if "fold" in reason:
        fold = family_end(family, "fold") if family else None
        where = f"folds at v = {fold:.5f}" if fold else "folds before this v"
        return "physics", (f"the sharp {family or 'branch'} {where}, and the phase-field state is "
                           f"past it: the jump is that fold, displaced by {v - fold:+.4f} in v"
                           if fold else f"the sharp branch {where}: the jump is that fold, displaced")
    if reason.startswith("topology"):
        change = abs(jump["W_after"] - jump["W_before"]) / abs(jump["W_before"])
        if math.isfinite(before["width_eps"]) and before["width_eps"] < RESOLVED_EPS:
            return "artefact", (f"{reason.split('(')[0].strip()}; {width}, under the "
                                f"{RESOLVED_EPS:g} eps the profile resolves")
        if change < 10 * GRID_PHASE:
            return "artefact", (f"{reason.split('(')[0].strip()}, and W changes by {change:.1e} of "
                                f"itself, within ten times the grid-phase noise ({GRID_PHASE:g})")
        return "artefact", f"no sharp counterpart: {reason.split('(')[0].strip()}; {width}"
    return "artefact", f"no sharp state near it ({reason[:90]}); {width}"


def _by_shapes(jump: dict) -> tuple[str, str]:
    """A jump with no state in the natural files (arclength only, and no natural point of
    its shape near it): not judged, rather than judged by its name."""
    return "not judged", ("no state of it in the natural files (an arclength-only jump, and no "
                          f"natural {jump['shapes'].split(' -> ')[0]} within {MATCH} in beta)")


# ------------------------------------------------------------------------ the picture
def phase_field_points(folder: Path) -> dict[str, dict]:
    from vesicle.io.branch_reader import read_branch

    points = {}
    for path in sorted(folder.glob("*.h5")):
        branch = read_branch(path)
        p = branch.points
        points[path.stem] = {"v": [float(x) for x in p["reduced_volume"]],
                             "e": [float(x) for x in p["reduced_energy"]]}
    return points


def draw(lines: dict, points: dict, jumps: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(12, 6.5))
    markers = {"fold": "^", "branch-point": "D", "contact": "s", "limit": "X"}
    for name, line in lines.items():
        v, e, index = line["v"], line["e"], line["index"]
        stable = np.where(index == 0, e, np.nan)
        unstable = np.where(index != 0, e, np.nan)
        ax.plot(v, stable, "-", color=FAMILIES[name], lw=2, label=f"sharp {name}")
        ax.plot(v, unstable, "--", color=FAMILIES[name], lw=1.5)
        for k, label in enumerate(line["labels"]):
            if label in markers:
                ax.plot(v[k], e[k], markers[label], color=FAMILIES[name], ms=8, mec="k")
    greys = plt.cm.Dark2(np.linspace(0, 1, max(len(points), 1)))  # apart from the lines' tab10
    for colour, (name, p) in zip(greys, points.items()):
        ax.plot(p["v"], p["e"], ".", ms=3, color=colour, alpha=0.6, label=f"phase field: {name}")
    for jump in jumps:
        if "after" in jump:
            b, a = jump["before"], jump["after"]
            ax.annotate("", xy=(_v_pf(jump, "after"), a["raw_e"]), xytext=(_v_pf(jump, "before"), b["raw_e"]),
                        arrowprops={"arrowstyle": "->", "color": "k" if jump["mark"] == "physics" else "grey",
                                    "lw": 1.0})
    for label, marker in markers.items():
        ax.plot([], [], marker, color="w", mec="k", label=f"sharp {label}")
    ax.set_xlim(0.4, 1.05)
    ax.set_ylim(0.9, 3.6)
    ax.set_xlabel("reduced volume v (sharp lines: v; phase-field points: their reduced_volume)")
    ax.set_ylabel("reduced energy e = W / 8 pi kappa")
    ax.set_title("Sharp families (c0 = 0; dashed: Morse index > 0) and the natural Fig. 6 branches\n"
                 "arrows: phase-field jumps (black: physics, grey: artefact)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _v_pf(jump: dict, side: str) -> float:
    return jump[side + "_v_pf"]


# ---------------------------------------------------------------------------- the block
def block_rows(jumps: list[dict]) -> list[list[str]]:
    rows = []
    for j in jumps:
        where = f"{j['beta']:.4f}" if math.isfinite(j["beta"]) else "(natural only)"
        natural = f"{j['beta_natural']:.4f}" if "beta_natural" in j else "-"
        shapes = j["shapes"]
        sharp = "-"
        if "before" in j:
            b = j["before"]
            sharp = f"{b['reduced_energy']:.4f}" if b["found"] else "none"
            if "after" in j:
                a = j["after"]
                shapes = f"{b['shape']} -> {a['shape']}"
                sharp += f" -> {a['reduced_energy']:.4f}" if a["found"] else " -> none"
            else:
                sharp += f" (at beta {j['proxy_beta']:.4f})"
        rows.append([j["scene"], where, natural, shapes, f"{j['v']:.4f}", sharp, f"**{j['mark']}**",
                     j["why"]])
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=REPO / "runs" / "paper-fig6",
                        help="the natural Fig. 6 sweep's folder of branch files")
    parser.add_argument("--image", type=Path, default=IMAGE)
    parser.add_argument("--doc", action="store_true", help="write the block into docs/bifurcation.md")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")  # a script may choose the backend; the library never does
    load = os.getloadavg()
    jumps = []
    for row in table_rows():
        jump = examine(args.runs, row)
        jump["mark"], jump["why"] = judge(jump)
        jumps.append(jump)
        print(f"{row['scene']:<28} {jump['v']:.4f} {jump['mark']:<9} {jump['why']}", flush=True)
    draw(sharp_lines(), phase_field_points(args.runs), jumps, args.image)
    text = markdown_table(["branch", "arclength jump at beta", "natural jump at beta", "shapes",
                           "v (prescribed)", "sharp e before -> after (bridge)", "mark", "why"],
                          block_rows(jumps))
    print(text)
    if args.doc:
        command = "python benchmarks/sharp_landscape.py --runs RUNS --doc"
        write_block(DOC, "sharp-landscape", text, run_header(command, load))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
