"""The two sharp estimates of a phase-field point, point by point, against the sharp model's
own converged state (docs/sharp-model.md, "Which estimate fills sharp_reduced_energy").

Phase-field points of four families are computed by continuing shipped scenes in memory
(``vesicle.continue_branch``) over windows that include the hard cases: the fat torus whose
hole closes, the stomatocyte past the sharp fold (the cherry at the paper's eps = 0.03), the
pancake that opens into a torus. At every recorded point, in the same process:

* the eps-extrapolation estimator (``analysis.sharp.SharpEstimator``, three extra solves,
  warm-started from the previous point of the same branch), with its error bar;
* the bridge (``analysis.sharp_counterpart.sharpen_field``: the zero level set fitted by the
  sharp meridian, Newton at the level set's v, continued to the prescribed v);
* the reference: the converged sharp state of the point's family at the prescribed v
  (``models.sharp.families.family_state``: continued along the family's shipped branch, the
  series refined to a tail of 1e-7), or why that family has none there (past its fold, its
  hole closed). The family is the phase-field shape's: genus 1 a torus, a cherry or round
  pot a stomatocyte, a gourd a prolate, a pancake or dimpled disc an oblate.

Costs: the plain point is the driver's wall time between two callbacks (solve, stability,
classification, recording); the estimator and the bridge are timed around their calls.

    python benchmarks/bench_sharp_bridge.py --quick             # two points a family
    python benchmarks/bench_sharp_bridge.py --out benchmarks/out/sharp-bridge.json --doc
    python benchmarks/bench_sharp_bridge.py --from benchmarks/out/sharp-bridge.json --doc
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from doctable import markdown_table, run_header, write_block  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "sharp-model.md"
CHERRY_AT_PAPER_EPS = ["model.eps=0.03", "grid.m=100", "grid.n=100", "domain.auto=false"]
SCENES = {
    # family: (config, overrides of the full run, of --quick)
    "oblate": ("configs/ball-pancake-torus.yaml",
               ["model.beta=5.4", "seed.shape=pancake", "continuation.step=0.1",
                "continuation.legs=[{to: 7.2}]"],
               ["model.beta=5.4", "seed.shape=pancake", "continuation.legs=[{to: 5.5}]"]),
    "prolate": ("configs/gourd.yaml",
                ["continuation.step=0.1", "continuation.legs=[{to: 6.5}, {to: 5.2}]"],
                ["continuation.legs=[{to: 6.0}]"]),
    "torus": ("configs/torus.yaml",
              ["model.beta=6.3", "continuation.legs=[{to: 5.2}]"],
              ["model.beta=5.9", "continuation.legs=[{to: 5.8}]"]),
    "stomatocyte": ("configs/cherry.yaml",
                    CHERRY_AT_PAPER_EPS + ["model.beta=7.3", "continuation.legs=[{to: 6.6}]"],
                    CHERRY_AT_PAPER_EPS + ["model.beta=6.8", "continuation.legs=[{to: 6.75}]"]),
}
QUICK_POINTS = 2
METHODS = {"est": "estimator", "bridge": "bridge", "fallback": "fallback"}
RIGHT_BRANCH = 1e-6
"""A bridge value within this (relative) of the reference is the reference's state."""


def sharp_v(alpha: float, beta: float) -> float:
    return 6.0 * math.sqrt(math.pi) * alpha / beta ** 1.5


TWO_SPHERES = "two spheres"
"""Two membranes (a longan, shell or pitomba: one inside the other; a twin bubble: side by
side): their sharp ground state at c0 = 0 is two round spheres, e = 2 exactly (each closed
surface has e >= 1, equality for a round sphere: Willmore), at any v < 1 nested and at
1/sqrt 2 <= v <= 1 apart. The one-meridian sharp model carries neither."""


def shape_key(shape) -> dict:
    """What the reference needs of a ShapeClass (kept in the rows, so that --from re-derives)."""
    return {"shape": shape.name, "components": shape.components, "genus": shape.genus,
            "cavities": shape.cavities, "aspect": float(shape.descriptors.get("aspect", 1.0))}


def reference_family(key: dict) -> str | None:
    """The sharp family of a phase-field shape (``shape_key``), or None (no family carries it)."""
    components, genus, cavities = key["components"], key["genus"], key["cavities"]
    if components == 1 and cavities == 0 and genus == 1:
        return "torus"
    if genus == 0 and ((components == 1 and cavities == 1) or (components == 2 and cavities == 0)):
        return TWO_SPHERES
    if components != 1 or cavities or genus:
        return None
    name = key["shape"]
    if name in ("cherry", "round-pot"):
        return "stomatocyte"
    if name == "gourd":
        return "prolate"
    if name in ("pancake", "dimpled-disc"):
        return "oblate"
    if name == "ball":
        return "oblate" if key["aspect"] < 1.0 else "prolate"
    return None


def reference(key: dict, v: float) -> dict:
    from vesicle.models.sharp.families import family_state

    family = reference_family(key)
    if family is None:
        return {"ref_family": "", "ref_e": math.nan, "ref_error": math.nan,
                "ref_reason": f"no sharp family has the {key['shape']}'s topology"}
    if family == TWO_SPHERES:
        apart = key["components"] == 2
        if v >= 1.0 or (apart and v < 1.0 / math.sqrt(2.0)):
            return {"ref_family": family, "ref_e": math.nan, "ref_error": math.nan,
                    "ref_reason": f"no two spheres {'apart' if apart else 'nested'} at v = {v:.4f}"}
        return {"ref_family": family, "ref_e": 2.0, "ref_error": 0.0, "ref_reason": ""}
    state = family_state(family, v)
    return {"ref_family": family, "ref_e": state.reduced_energy, "ref_error": state.energy_error,
            "ref_index": state.morse_index, "ref_modes": state.modes, "ref_reason": state.reason}


def rereferenced(rows: list[dict]) -> list[dict]:
    """The rows with their references computed again by this code (``--from`` with
    ``--rereference``); rows written before shape_key was kept get it from the shape's name."""
    names = {"longan": (1, 0, 1), "shell": (1, 0, 1), "pitomba": (1, 0, 1), "twin-bubble": (2, 0, 0)}
    out = []
    for row in rows:
        if "components" not in row:
            components, genus, cavities = names.get(row["shape"], (1, row["genus"], 0))
            row = dict(row, components=components, cavities=cavities, aspect=row.get("aspect", 1.0))
            row["genus"] = genus if row["shape"] in names else row["genus"]
        out.append({**row, **reference(row, row["v"])})
    return out


def run_scene(family: str, config: str, overrides: list, max_points: int | None) -> list[dict]:
    import vesicle
    from vesicle.analysis.sharp import SharpEstimator
    from vesicle.analysis.sharp_counterpart import sharpen_field
    from vesicle.continuation.start import grid_for, problem_for
    from vesicle.models.phasefield.grid import unfold
    from vesicle.shapes.classify import resolution

    extra = [] if max_points is None else [f"continuation.max_points={max_points}"]
    scene = vesicle.load_scene(config, overrides + extra)
    frame = grid_for(scene)
    estimator = SharpEstimator()
    state = {"last": time.perf_counter(), "prev": None, "branch": None}
    rows = []

    def callback(point, record):
        plain = time.perf_counter() - state["last"]
        problem = problem_for(scene, frame, 0.0 if frame.mirror else 1.0, beta=point.beta)
        same = state["branch"] == (point.branch, record["leg"]) and record["kind"] == "step"
        start = time.perf_counter()
        est = estimator(scene, problem, point.u, point.lam_area, state["prev"] if same else None)
        est_seconds = time.perf_counter() - start
        state["prev"] = est if est.ok else None
        v = sharp_v(scene.model.alpha, point.beta)
        start = time.perf_counter()
        bridge = sharpen_field(frame, point.u, v, 0.0)
        bridge_seconds = time.perf_counter() - start
        res = resolution(*unfold(frame, point.u), problem.eps)
        key = shape_key(point.shape)
        row = {"family": family, "beta": point.beta, "kind": record["kind"], "v": v, **key,
               "width_eps": res.width_eps, "thin": res.narrowest.phase if res.narrowest else "",
               "raw": point.diagnostics.reduced_energy, "plain_seconds": plain,
               "est_e": est.e, "est_error": est.e_error, "est_reason": est.reason,
               "est_seconds": est_seconds, "bridge_found": bridge.found, "bridge_reason": bridge.reason,
               "bridge_e": bridge.reduced_energy if bridge.reduced_energy is not None else math.nan,
               "bridge_genus": bridge.genus, "bridge_index": bridge.morse_index,
               "bridge_distance": bridge.distance, "bridge_neck": bridge.neck_radius,
               "bridge_modes": bridge.modes, "bridge_seconds": bridge_seconds,
               **reference(key, v)}
        rows.append(row)
        print(line(row), flush=True)
        state["branch"] = (point.branch, record["leg"])
        state["last"] = time.perf_counter()

    vesicle.continue_branch(scene, callback=callback)
    return rows


# ----------------------------------------------------------------------- judging a point
def relative(value: float, ref: float) -> float:
    return (value - ref) / ref if math.isfinite(value) and math.isfinite(ref) else math.nan


def verdict(row: dict, method: str) -> str:
    """What one method did at one point, against the reference: ``right`` (a value within its
    bar: the estimator's stated one, the bridge's RIGHT_BRANCH), ``off`` (a value outside it),
    ``refused`` (no value though the family has a state), ``false`` (a value where the family
    has none), ``declined`` (no value, and none exists)."""
    if method == "fallback":
        return verdict(row, "est" if uses_estimator(row) else "bridge")
    has_ref = math.isfinite(row["ref_e"])
    if method == "est":
        value, bar = row["est_e"], row["est_error"]
        given = not row["est_reason"] and math.isfinite(value)
    else:
        value, bar = row["bridge_e"], RIGHT_BRANCH * abs(row["ref_e"]) if has_ref else math.nan
        given = bool(row["bridge_found"])
    if not given:
        return "refused" if has_ref else "declined"
    if not has_ref:
        return "false"
    return "right" if abs(value - row["ref_e"]) <= bar else "off"


def uses_estimator(row: dict) -> bool:
    """Whether analysis.sharp_counterpart.SharpFallback hands this point to the estimator: the
    bridge refused its topology (several membrane curves)."""
    return not row["bridge_found"] and row["bridge_reason"].startswith("topology")


def value(row: dict, method: str) -> float:
    if method == "fallback":
        method = "est" if uses_estimator(row) else "bridge"
    return row[f"{method}_e"]


def seconds(row: dict, method: str) -> float:
    if method == "fallback":
        return row["bridge_seconds"] + (row["est_seconds"] if uses_estimator(row) else 0.0)
    return row[f"{method}_seconds"]


def line(row: dict) -> str:
    est = (f"{row['est_e']:.6f} +- {row['est_error']:.1e}" if not row["est_reason"]
           else f"refused ({row['est_reason'][:50]})")
    bridge = f"{row['bridge_e']:.6f}" if row["bridge_found"] else f"none ({row['bridge_reason'][:50]})"
    return (f"{row['family']:<11} beta {row['beta']:.3f} v {row['v']:.4f} {row['shape']:<12} "
            f"ref {row['ref_e']:.6f} est {est} bridge {bridge} | plain {row['plain_seconds']:.2f}s "
            f"est {row['est_seconds']:.2f}s bridge {row['bridge_seconds']:.2f}s")


def percent(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{100 * x:+.3f}%"


def point_rows(rows: list[dict]) -> list[list[str]]:
    table = []
    for r in rows:
        ref = f"{r['ref_e']:.6f} ({r['ref_family']})" if math.isfinite(r["ref_e"]) else \
            f"none: {r['ref_reason']}"
        est = (f"{r['est_e']:.6f} +- {r['est_error']:.1e}" if not r["est_reason"]
               else f"refused: {r['est_reason'][:70]}")
        bridge = (f"{r['bridge_e']:.6f} (genus {r['bridge_genus']}, index {r['bridge_index']})"
                  if r["bridge_found"] else f"none: {r['bridge_reason'][:90]}")
        width = "-" if not math.isfinite(r["width_eps"]) else \
            f"{r['width_eps']:.1f} ({'neck' if r['thin'] == 'body' else 'gap'})"
        table.append([r["family"], f"{r['v']:.4f}", r["shape"], width, f"{r['raw']:.5f}", ref, est,
                      percent(relative(r["est_e"], r["ref_e"])) + f" {verdict(r, 'est')}", bridge,
                      percent(relative(r["bridge_e"], r["ref_e"])) + f" {verdict(r, 'bridge')}",
                      f"{r['est_seconds'] / r['plain_seconds']:.2f}",
                      f"{r['bridge_seconds'] / r['plain_seconds']:.3f}"])
    return table


def summaries(rows: list[dict]) -> list[dict]:
    out = []
    for family in [f for f in SCENES if any(r["family"] == f for r in rows)] + ["all"]:
        mine = [r for r in rows if family in ("all", r["family"])]
        entry = {"family": family, "points": len(mine),
                 "referenced": sum(math.isfinite(r["ref_e"]) for r in mine)}
        for method in METHODS:
            verdicts = [verdict(r, method) for r in mine]
            errors = [abs(relative(value(r, method), r["ref_e"])) for r, v in zip(mine, verdicts)
                      if v in ("right", "off")]
            entry[method] = {k: verdicts.count(k) for k in ("right", "off", "refused", "false", "declined")}
            entry[method]["worst"] = max(errors, default=math.nan)
            entry[method]["seconds"] = statistics.median(seconds(r, method) for r in mine)
            entry[method]["most"] = max(seconds(r, method) for r in mine)
            entry[method]["ratio"] = statistics.median(seconds(r, method) / r["plain_seconds"] for r in mine)
            entry[method]["total_ratio"] = (sum(seconds(r, method) for r in mine)
                                            / sum(r["plain_seconds"] for r in mine))
        entry["plain_seconds"] = statistics.median(r["plain_seconds"] for r in mine)
        out.append(entry)
    return out


def summary_rows(found: list[dict]) -> list[list[str]]:
    table = []
    for s in found:
        for method, name in METHODS.items():
            m = s[method]
            table.append([s["family"], name, f"{s['points']} ({s['referenced']})", str(m["right"]),
                          str(m["off"]), str(m["refused"]), str(m["false"]), str(m["declined"]),
                          "-" if not math.isfinite(m["worst"]) else f"{100 * m['worst']:.2g}%",
                          f"{m['seconds']:.3g} (max {m['most']:.3g})", f"{s['plain_seconds']:.3g}",
                          f"{m['ratio']:.3g}", f"{m['total_ratio']:.3g}"])
    return table


def report(rows: list[dict]) -> str:
    found = summaries(rows)
    head = markdown_table(
        ["family", "method", "points (with a sharp state)", "right", "off", "refused", "false",
         "declined", "worst error (right or off)", "s / point (median, max)", "plain s / point",
         "x plain (median)", "x plain (sums)"],
        summary_rows(found))
    body = markdown_table(
        ["family", "v", "phase-field shape", "narrowest (eps)", "raw e", "reference e",
         "estimator e", "error", "bridge e", "error", "estimator x plain", "bridge x plain"],
        point_rows(rows))
    return (head + "\n\nright: within the stated bar (the estimator's +-; the bridge's "
            f"{RIGHT_BRANCH:g}); off: a value outside it; refused: no value though a sharp state of "
            "the family exists; false: a value where none exists; declined: no value, rightly. "
            "fallback: the bridge, and the estimator where the bridge refuses a topology "
            "(analysis.sharp_counterpart.SharpFallback). x plain: its seconds over the plain point's, the "
            "median of the ratios and the ratio of the sums.\n\n" + body)


def cold(config: str, beta: float) -> None:
    """One point solved afresh and estimated without a warm chain, against its reference (the
    check that found the warm chain behind the prolates' errors near the sphere)."""
    import vesicle
    from vesicle.analysis.sharp import SharpEstimator
    from vesicle.continuation.start import solve_scene
    from vesicle.models.phasefield.grid import unfold
    from vesicle.shapes.classify import classify

    scene = vesicle.load_scene(config, [f"model.beta={beta}"])
    solved = solve_scene(scene)
    est = SharpEstimator()(scene, solved.problem, solved.result.u, solved.result.area_multiplier)
    key = shape_key(classify(*unfold(solved.problem.grid, solved.result.u)))
    ref = reference(key, est.v)
    print(f"{config} beta {beta}: v {est.v:.6f} {key['shape']} estimator {est.e:.6f} +- "
          f"{est.e_error:.1e} (cold) reference {ref['ref_e']:.6f} ({ref['ref_family']}) "
          f"error {100 * relative(est.e, ref['ref_e']):+.3f}%")
    for s in est.solves:
        print(f"  eps {s.eps:.4f} h {s.h:.4f} grid {s.grid} corrected e {s.e:.6f} {s.shape}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="*", default=list(SCENES), choices=list(SCENES))
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_POINTS} points a family")
    parser.add_argument("--out", type=Path, help="write the points (JSON)")
    parser.add_argument("--from", dest="source", type=Path, help="read the points written before")
    parser.add_argument("--cold", nargs=2, metavar=("CONFIG", "BETA"),
                        help="only: one point of CONFIG at BETA, estimated without a warm chain")
    parser.add_argument("--rereference", action="store_true",
                        help="with --from: compute the references again with this code")
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/sharp-model.md")
    args = parser.parse_args(argv)
    if args.cold:
        cold(args.cold[0], float(args.cold[1]))
        return 0
    load = os.getloadavg()
    if args.source:
        data = json.loads(args.source.read_text())
        if args.rereference:
            data["rows"] = rereferenced(data["rows"])
            data["header"] += " References recomputed by `--from JSON --rereference`."
    else:
        rows = []
        for family in args.families:
            config, full, quick = SCENES[family]
            rows += run_scene(family, config, quick if args.quick else full,
                              QUICK_POINTS if args.quick else None)
        command = "python benchmarks/bench_sharp_bridge.py" + (" --quick" if args.quick else "")
        if args.families != list(SCENES):
            command += " --families " + " ".join(args.families)
        data = {"rows": rows, "command": command, "header": run_header(command, load)}
    text = report(data["rows"])
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(data, indent=1, default=float))
    if args.doc:
        write_block(DOC, "sharp-bridge", text, data["header"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
