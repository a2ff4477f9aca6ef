"""Figures: density plots of phi (paper Fig. 1), the energy landscape of branch files
(Fig. 6) and single branches with their shape sequences (Figs. 7-21) and 3D views (Fig. 5).

Diagrams are drawn from the files alone: the point and jump tables say everything about
the paths, and phi is read only for the few shapes shown. Uses matplotlib's
non-interactive Agg backend: no display is needed.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from .diagnostics import mirrored_field, sphere_area, zero_level_loops  # noqa: E402
from .errors import StorageError  # noqa: E402
from .grid import Grid  # noqa: E402

log = logging.getLogger(__name__)

PAPER_STYLE = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "lines.linewidth": 1.1,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.03,
    # TrueType in the PDF: journals' checks reject Type 3 fonts and editors can change
    # the text. One face only (no bold or italic): each embedded face costs ~0.5 s.
    "pdf.fonttype": 42,
}

# Okabe-Ito without its yellow, which is unreadable as a line on white paper.
PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]
DIRECTION_STYLE = {1: "-", -1: (0, (4.0, 1.6)), 0: "-"}
ENERGY_LABEL = {"W": "bending energy W", "e": "reduced energy e"}
ENERGY_COLUMN = {"W": "W", "e": "reduced_energy"}
MAIN_KINDS = ("start", "step")
FIGURE_WIDTH = 7.0  # inches: a two-column journal figure
MAX_THUMBNAIL_ROWS = 10


def density_axes(ax, grid: Grid, u: np.ndarray, title: str | None = None, contour: bool = True,
                 colorbar: bool = True, contour_color: str = "tab:red", labels: bool = True):
    """Density plot of phi on the full meridian plane (the section mirrored about r = 0)."""
    r, z, phi = mirrored_field(grid, np.asarray(u).reshape(grid.shape))
    mesh = ax.pcolormesh(r, z, phi.T, cmap="gray", vmin=-1.0, vmax=1.0, shading="nearest",
                         rasterized=True)
    if contour and phi.max() > 0.0 > phi.min():
        ax.contour(r, z, phi.T, levels=[0.0], colors=contour_color, linewidths=0.8)
    ax.set_aspect("equal")
    if labels:
        ax.set_xlabel("r")
        ax.set_ylabel("z")
    if title:
        ax.set_title(title)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, shrink=0.8, label="phi")
    return mesh


def save_density(path: str | Path, grid: Grid, u: np.ndarray, title: str | None = None) -> Path:
    path = Path(path)
    with plt.rc_context(PAPER_STYLE):
        fig, ax = plt.subplots(figsize=(4.0, 4.0 * grid.z_length / (2 * grid.r_max) + 0.6))
        density_axes(ax, grid, u, title=title)
        fig.savefig(path)
        plt.close(fig)
    return path


# ------------------------------------------------------------------ branch files as paths
@dataclass
class Segment:
    """Points of one leg on one branch, in beta order: one unbroken curve."""

    leg: int
    direction: int
    rows: np.ndarray


@dataclass(eq=False)
class BranchView:
    """What the plots need of a branch file, from its tables alone."""

    branch: object  # storage.Branch
    label: str = ""       # in the legend
    short: str = ""       # beside its row of thumbnails
    segments: list = field(default_factory=list)
    jumps: list = field(default_factory=list)        # dicts, with rows row_before/row_after
    transitions: list = field(default_factory=list)
    main_path: list = field(default_factory=list)    # rows in the order the sweep passed them
    leg_ends: list = field(default_factory=list)     # rows

    @property
    def points(self) -> dict:
        return self.branch.points

    def energy(self, energy: str) -> np.ndarray:
        return np.asarray(self.points[ENERGY_COLUMN[energy]], dtype=float)


def _states(points: dict) -> list[dict]:
    out = []
    for text in points["state"]:
        try:
            out.append(json.loads(text) if text else {})
        except ValueError:
            out.append({})
    return out


def branch_view(branch) -> BranchView:
    """Cut a branch file's points into unbroken curves, jumps and the sweep's main path.

    Branch ids in the file are those the driver gave when it first saw a point; a
    bracket that turned out continuous (a ``transition``, or a false alarm with no
    record) was relabelled only in memory, so its ids are merged here: through the
    transition records and through each step's ``state.prev`` (the point it continued
    from).
    """
    pts = branch.points
    n = len(pts["index"])
    view = BranchView(branch=branch)
    if n == 0:
        return view
    row_of = {int(v): k for k, v in enumerate(pts["index"])}
    ids = [int(b) for b in pts["branch"]]
    parent: dict[int, int] = {}

    def root(b):
        parent.setdefault(b, b)
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        return b

    def union(a, b):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)

    states = _states(pts)
    kinds = pts["kind"]
    legs = np.asarray(pts["leg"], dtype=int)
    # The point each step continued from; a leg's first step continues from the last one.
    links = []
    for i, state in enumerate(states):
        prev = state.get("prev", -1)
        if kinds[i] == "step" and prev is not None and int(prev) in row_of:
            links.append((row_of[int(prev)], i))
            union(ids[i], ids[row_of[int(prev)]])

    records = []
    jumps = branch.jumps
    for k in range(len(jumps.get("kind", []))):
        rec = {name: jumps[name][k] for name in jumps}
        before, after = int(rec["point_before"]), int(rec["point_after"])
        if before not in row_of or after not in row_of:
            log.warning("%s: jump record %d refers to points %d/%d that are not in the file; "
                        "skipped", branch.path, k, before, after)
            continue
        rec["row_before"], rec["row_after"] = row_of[before], row_of[after]
        records.append(rec)
        if rec["kind"] == "jump":
            view.jumps.append(rec)
        else:
            view.transitions.append(rec)
            union(ids[rec["row_before"]], ids[rec["row_after"]])

    groups: dict[tuple[int, int], set] = {}
    for i in range(n):
        groups.setdefault((int(legs[i]), root(ids[i])), set()).add(i)
    # Each leg starts where the previous one stopped: join that point to the leg's curve.
    for src, dst in links:
        if legs[src] != legs[dst]:
            key = (int(legs[dst]), root(ids[dst]))
            groups[key].add(src)
    events = branch.events
    for kind, leg, point in zip(events.get("kind", []), events.get("leg", []),
                                events.get("point", [])):
        if kind == "leg_end" and int(point) in row_of:
            row = row_of[int(point)]
            view.leg_ends.append(row)
            key = (int(leg) + 1, root(ids[row]))
            if key in groups:
                groups[key].add(row)

    directions = np.asarray(pts["direction"], dtype=int)
    beta = np.asarray(pts["beta"], dtype=float)
    for (leg, _), members in sorted(groups.items()):
        rows = np.array(sorted(members, key=lambda r: (beta[r], r)), dtype=int)
        dirs = directions[(legs == leg) & (directions != 0)]
        direction = int(dirs[0]) if dirs.size else 0
        view.segments.append(Segment(leg=leg, direction=direction, rows=rows))

    # The main path in sweep order: start and step points, with each bracket's two ends
    # where the bracket closed (its last point).
    closing: dict[int, list] = {}
    for rec in records:
        closing.setdefault(int(rec["last_point"]), []).append(rec)
    path = []
    for i in range(n):
        if kinds[i] in MAIN_KINDS:
            path.append(i)
        for rec in closing.get(int(pts["index"][i]), []):
            path.extend([rec["row_before"], rec["row_after"]])
    dedup = []
    for row in path:
        if not dedup or dedup[-1] != row:
            dedup.append(row)
    view.main_path = dedup
    if not view.leg_ends and dedup:
        view.leg_ends = [dedup[-1]]
    return view


# ------------------------------------------------------------------------ finding files
def _is_branch_file(path: Path) -> tuple[bool, str]:
    from .storage import open_branch

    try:
        with open_branch(path):
            return True, ""
    except StorageError as exc:
        return False, str(exc).removeprefix(f"{path}: ")


def _collect(paths) -> list[tuple[Path, bool]]:
    """(branch file, named explicitly) for each file among ``paths``, in order, once."""
    found: list[tuple[Path, bool]] = []
    seen = set()
    for path in map(Path, paths):
        if path.is_dir():
            candidates = sorted(p for p in path.rglob("*.h5") if p.is_file())
        elif path.exists():
            candidates = [path]
        else:
            raise StorageError(f"{path}: no such file or folder")
        other_results: list[str] = []
        for candidate in candidates:
            ok, why = _is_branch_file(candidate)
            if not ok:
                if candidate == path:
                    raise StorageError(f"{path}: {why}")
                if why.startswith("is a vesicle-"):
                    other_results.append(str(candidate.relative_to(path)))
                else:
                    log.warning("%s: skipped (%s)", candidate, why)
                continue
            if candidate.resolve() not in seen:
                seen.add(candidate.resolve())
                found.append((candidate, candidate == path))
        if other_results:
            # runs/ folders mix solve and continue results: one line for all of them
            shown = ", ".join(other_results[:6]) + (", ..." if len(other_results) > 6 else "")
            log.warning("%s: skipped %d vesicle result file(s) that are not branch files: %s",
                        path, len(other_results), shown)
    if not found:
        where = ", ".join(str(p) for p in paths) or "(no paths)"
        raise StorageError(f"no branch files in {where}: run 'vesicle continue' first, or "
                           "pass the folders holding its NAME.h5 files")
    return found


def branch_files(paths) -> list[Path]:
    """Branch files among ``paths``: files as given, folders searched recursively.

    Files named explicitly must be branch files; inside folders, other ``*.h5`` files
    (solve results, foreign HDF5) are skipped with a warning.
    """
    return [path for path, _ in _collect(paths)]


def _load_views(files: list[tuple[Path, bool]]) -> list[BranchView]:
    from .storage import read_branch

    views = []
    for path, explicit in files:
        try:
            branch = read_branch(path)
        except StorageError as exc:
            if explicit:
                raise
            log.warning("%s", exc)
            continue
        if len(branch) == 0:
            log.warning("%s: no points yet; skipped", path)
            continue
        views.append(branch_view(branch))
    if not views:
        raise StorageError("no points to plot: no branch file given has any ("
                           + ", ".join(str(p) for p, _ in files) + ")")
    names = [v.branch.scene.name for v in views]
    for view, name in zip(views, names):
        view.label = view.short = name
        if names.count(name) > 1:
            folder = view.branch.path.parent.name
            view.label = f"{name} ({folder}/{view.branch.path.name})"
            view.short = f"{folder}/{name}"
    return views


def _outputs(stem: Path) -> list[Path]:
    if stem.suffix.lower() in (".png", ".pdf"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    return [stem.parent / (stem.name + ".png"), stem.parent / (stem.name + ".pdf")]



def _keep_inside(ax, label, direction: int) -> None:
    """Put a jump label on the other side of its point if it would leave the axes there."""
    renderer = ax.figure.canvas.get_renderer()
    box, frame = label.get_window_extent(renderer), ax.get_window_extent(renderer)
    if (direction > 0 and box.x1 > frame.x1) or (direction < 0 and box.x0 < frame.x0):
        label.set_ha("right" if direction > 0 else "left")
        label.set_position((-4 * direction, 0))

def _save(fig, stem: Path) -> list[Path]:
    """Write STEM.png and STEM.pdf with the layout of the last draw.

    The layout is frozen and the tight box computed once: every further draw would rerun
    the constrained layout (the arrows were placed for this one) and cost seconds.
    """
    written = _outputs(stem)
    try:
        renderer = fig.canvas.get_renderer()
        fig.set_layout_engine("none")
        box = fig.get_tightbbox(renderer).padded(PAPER_STYLE["savefig.pad_inches"])
        # fontTools logs every step of subsetting the PDF's font at INFO
        quiet = logging.getLogger("fontTools")
        level = quiet.level
        quiet.setLevel(max(level, logging.WARNING))
        try:
            for path in written:
                fig.savefig(path, bbox_inches=box)
        finally:
            quiet.setLevel(level)
    finally:
        plt.close(fig)
    return written


# -------------------------------------------------------------------------- energy axes
def _shape_name(points: dict, row: int) -> str:
    return str(points["shape"][row]) or "?"


def _energy_factor(views: list[BranchView]) -> float | None:
    """W / e if every file has the same one (the same kappa), else None."""
    factors = []
    for view in views:
        W, e = view.energy("W"), view.energy("e")
        ok = np.isfinite(W) & np.isfinite(e) & (e != 0)
        if ok.any():
            factors.append(float(np.median(W[ok] / e[ok])))
    if factors and max(factors) - min(factors) <= 1e-9 * abs(max(factors)):
        return factors[0]
    return None


def _draw_sphere_area(ax, views: list[BranchView]) -> None:
    alphas = sorted({round(float(v.branch.scene.model.alpha), 12) for v in views})
    areas = [sphere_area(a) for a in alphas]
    lo = min(areas)
    ax.axvspan(-1e9, lo, color="0.90", lw=0, zorder=0)
    for alpha, area in zip(alphas, areas):
        ax.axvline(area, color="0.35", lw=0.7, zorder=1)
        label = f"sphere of volume {alpha:g}: β = {area:.4f}" if len(alphas) > 1 else \
            f"sphere: β = {area:.4f}"
        ax.text(area, 0.985, " " + label, transform=ax.get_xaxis_transform(), rotation=90,
                ha="left", va="top", fontsize=6, color="0.35")
    ax.text(lo, 0.015, "no shape exists  ", transform=ax.get_xaxis_transform(), rotation=90,
            ha="right", va="bottom", fontsize=6, color="0.45")


def _set_limits(ax, views: list[BranchView], energy: str) -> None:
    betas = np.concatenate([np.asarray(v.points["beta"], dtype=float) for v in views])
    values = np.concatenate([v.energy(energy) for v in views])
    ok = np.isfinite(betas) & np.isfinite(values)
    if not ok.any():
        raise StorageError(f"no point has a finite {ENERGY_COLUMN[energy]} to plot ("
                           + ", ".join(str(v.branch.path) for v in views) + ")")
    betas, values = betas[ok], values[ok]
    spheres = [sphere_area(float(v.branch.scene.model.alpha)) for v in views]
    lo = min(betas.min(), min(spheres))
    hi = max(betas.max(), max(spheres))
    span = max(hi - lo, 1e-3)
    ax.set_xlim(lo - 0.05 * span, hi + 0.05 * span)
    vlo, vhi = values.min(), values.max()
    vspan = max(vhi - vlo, 1e-3 * max(abs(vhi), 1.0))
    # headroom for the jump labels and the sphere's label at the top
    ax.set_ylim(vlo - 0.08 * vspan, vhi + 0.18 * vspan)


def _arrows(ax, beta: np.ndarray, value: np.ndarray, direction: int, colour, scale: float = 1.0):
    """Arrowheads along a curve pointing the way the sweep went (as in the paper's figures).

    Placed by length on the page, so long curves get several and short ones one; up and
    down legs put theirs at different places, since reversible branches overlap.
    """
    if direction == 0 or len(beta) < 2:
        return
    xy = ax.transData.transform(np.column_stack([beta, value]))
    steps = np.hypot(*np.diff(xy, axis=0).T)
    length = float(steps.sum())
    per_inch = ax.figure.dpi
    if length < 0.12 * per_inch:
        return
    s = np.concatenate([[0.0], np.cumsum(steps)])
    count = max(1, int(length / (1.3 * per_inch)))
    offset = 0.4 if direction > 0 else 0.6
    head = 0.06 * per_inch * scale
    for k in range(count):
        at = (k + offset) / count * length
        tip = np.array([np.interp(at + 0.5 * head * direction, s, xy[:, 0]),
                        np.interp(at + 0.5 * head * direction, s, xy[:, 1])])
        tail = np.array([np.interp(at - 0.5 * head * direction, s, xy[:, 0]),
                         np.interp(at - 0.5 * head * direction, s, xy[:, 1])])
        if np.hypot(*(tip - tail)) < 1e-6:
            continue
        inverse = ax.transData.inverted()
        ax.annotate("", xy=inverse.transform(tip), xytext=inverse.transform(tail),
                    arrowprops=dict(arrowstyle="-|>,head_length=0.55,head_width=0.3",
                                    color=colour, lw=0.0, shrinkA=0, shrinkB=0,
                                    mutation_scale=11 * scale),
                    zorder=6)


def _draw_view(ax, view: BranchView, energy: str, colour, marker: str = "o",
               label_jumps: bool = True, label_transitions: bool = True) -> None:
    """One file's curves, points, jumps and transitions (arrows come later, see _arrows)."""
    pts = view.points
    beta = np.asarray(pts["beta"], dtype=float)
    value = view.energy(energy)
    stable = np.asarray(pts["stable"], dtype=int)
    for seg in view.segments:
        rows = seg.rows[np.isfinite(value[seg.rows]) & np.isfinite(beta[seg.rows])]
        if rows.size == 0:
            continue
        ax.plot(beta[rows], value[rows], color=colour, ls=DIRECTION_STYLE[seg.direction],
                lw=1.1, zorder=3, solid_capstyle="round")
        # Unstable stretches are drawn hollow, like their markers: a white core.
        bad = stable[rows] == 0
        run = bad[1:] & bad[:-1]
        if run.any():
            xs = np.where(np.concatenate([run, [False]]) | np.concatenate([[False], run]),
                          beta[rows], np.nan)
            ys = np.where(np.isfinite(xs), value[rows], np.nan)
            ax.plot(xs, ys, color="white", lw=0.45, zorder=3.5, solid_capstyle="butt")
    for rec in view.jumps:
        b0, b1 = beta[rec["row_before"]], beta[rec["row_after"]]
        v0, v1 = value[rec["row_before"]], value[rec["row_after"]]
        if not all(np.isfinite([b0, b1, v0, v1])):
            continue
        ax.annotate("", xy=(b1, v1), xytext=(b0, v0),
                    arrowprops=dict(arrowstyle="-|>,head_length=0.5,head_width=0.25",
                                    color=colour, lw=0.9, ls=(0, (1.2, 1.4)), shrinkA=1.5,
                                    shrinkB=1.5, mutation_scale=10), zorder=3)
        if label_jumps:
            # Beyond the old branch's end, at its level, nothing else of this file is drawn.
            direction = int(rec["direction"]) or 1
            label = ax.annotate(
                f"β = {b0:.4f}\n{rec['shape_from']} → {rec['shape_to']}",
                xy=(b0, v0), xytext=(4 * direction, 0), textcoords="offset points",
                ha="left" if direction > 0 else "right", va="center", fontsize=6,
                color=colour, zorder=6, clip_on=True,  # never over the axis labels
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
            _keep_inside(ax, label, direction)
    labelled = set()
    for rec in view.transitions:
        b1, v1 = beta[rec["row_after"]], value[rec["row_after"]]
        if not (np.isfinite(b1) and np.isfinite(v1)):
            continue
        ax.plot([b1], [v1], ls="none", marker="|", ms=7, mew=0.8, color="0.3", zorder=5)
        # The same change seen on the way back gets one label.
        key = (frozenset((rec["shape_from"], rec["shape_to"])), round(float(b1), 2))
        if label_transitions and key not in labelled:
            labelled.add(key)
            back = any(frozenset((r["shape_from"], r["shape_to"])) == key[0]
                       and r["shape_from"] == rec["shape_to"] for r in view.transitions)
            arrow = "↔" if back else "→"
            ax.annotate(f"{rec['shape_from']} {arrow} {rec['shape_to']}", xy=(b1, v1),
                        xytext=(0, -7), textcoords="offset points", ha="center", va="top",
                        fontsize=5.5, color="0.35", zorder=6)


def _legend_handles(views: list[BranchView], colours, markers, energy: str) -> list:
    handles = [Line2D([], [], color=c, marker=m, ms=3.2, label=v.label)
               for v, c, m in zip(views, colours, markers)]
    directions = {seg.direction for v in views for seg in v.segments}
    if 1 in directions:
        handles.append(Line2D([], [], color="0.2", ls=DIRECTION_STYLE[1], label="β increasing"))
    if -1 in directions:
        handles.append(Line2D([], [], color="0.2", ls=DIRECTION_STYLE[-1], label="β decreasing"))
    if any(v.jumps for v in views):
        handles.append(Line2D([], [], color="0.2", ls=(0, (1.2, 1.4)), lw=0.9,
                              label="jump"))
    if any(v.transitions for v in views):
        handles.append(Line2D([], [], color="0.3", ls="none", marker="|", ms=7, mew=0.8,
                              label="shape class changes"))
    stable = np.concatenate([np.asarray(v.points["stable"], dtype=int) for v in views])
    if (stable == 0).any():
        handles.append(Line2D([], [], color="0.2", ls="none", marker="o", ms=4.4, mfc="white",
                              mew=0.8, label="unstable (Hessian)"))
    if (stable == -1).all():
        handles.append(Line2D([], [], color="none", label="(stability not computed)"))
    return handles


def _legend_grid(files: list, styles: list, width: int = 5) -> tuple[list, int]:
    """Handles and column count for a legend whose rows read left to right: the files
    first, then the line styles on rows of their own (matplotlib fills by column)."""
    if len(files) + len(styles) <= width + 1:
        return files + styles, len(files) + len(styles)
    ncol = min(width, max(len(files), len(styles)))
    blank = Line2D([], [], color="none", label=" ")
    rows = []
    for group in (files, styles):
        for k in range(0, len(group), ncol):
            chunk = group[k:k + ncol]
            rows.append(chunk + [blank] * (ncol - len(chunk)))
    return [row[c] for c in range(ncol) for row in rows], ncol


def _energy_axes(ax, views: list[BranchView], energy: str, colours, markers, legend: str,
                 label_jumps: bool = True, label_transitions: bool = True,
                 secondary: bool = True):
    """The energy landscape of ``views`` on ``ax``: W (or e) against beta."""
    for view, colour, marker in zip(views, colours, markers):
        _draw_view(ax, view, energy, colour, marker, label_jumps=label_jumps,
                   label_transitions=label_transitions)
    _set_limits(ax, views, energy)
    _draw_sphere_area(ax, views)
    ax.set_xlabel("area β")
    ax.set_ylabel(ENERGY_LABEL[energy])
    ax.minorticks_on()
    ax.grid(True, which="major", color="0.88", lw=0.5, zorder=0)
    ax.set_axisbelow(True)
    factor = _energy_factor(views) if secondary else None
    if factor:
        if energy == "W":
            sec = ax.secondary_yaxis("right", functions=(lambda w: w / factor,
                                                         lambda e: e * factor))
            sec.set_ylabel("reduced energy e")
        else:
            sec = ax.secondary_yaxis("right", functions=(lambda e: e * factor,
                                                         lambda w: w / factor))
            sec.set_ylabel("bending energy W")
        sec.tick_params(labelsize=7)
    handles = _legend_handles(views, colours, markers, energy)
    if legend == "figure":
        handles, ncol = _legend_grid(handles[:len(views)], handles[len(views):])
        ax.figure.legend(handles=handles, loc="outside upper center", frameon=False, ncol=ncol,
                         handlelength=2.6, columnspacing=1.6)
    else:
        ax.legend(handles=handles, loc=legend, frameon=True, framealpha=0.9, edgecolor="0.8",
                  handlelength=2.6)
    return factor


def _markers(ax, view: BranchView, energy: str, colour, marker: str) -> None:
    """The computed points: filled, hollow if unstable, small for bisection midpoints.

    Where points crowd (thousands on a curve) only those at least a few points apart on
    the page get a marker, so the line and its arrows stay visible; the ends of jumps,
    legs and transitions always get theirs.
    """
    pts = view.points
    beta = np.asarray(pts["beta"], dtype=float)
    value = view.energy(energy)
    stable = np.asarray(pts["stable"], dtype=int)
    main = set(view.main_path)
    keep_always = {view.main_path[0]} if view.main_path else set()
    keep_always.update(view.leg_ends)
    for rec in view.jumps + view.transitions:
        keep_always.update((rec["row_before"], rec["row_after"]))
    spacing = 6.0 * ax.figure.dpi / 72.0
    for seg in view.segments:
        rows = seg.rows[np.isfinite(value[seg.rows]) & np.isfinite(beta[seg.rows])]
        if rows.size == 0:
            continue
        xy = ax.transData.transform(np.column_stack([beta[rows], value[rows]]))
        shown = np.zeros(rows.size, dtype=bool)
        last = None
        for k, row in enumerate(rows):
            if row in keep_always or last is None or np.hypot(*(xy[k] - last)) >= spacing:
                shown[k] = True
                last = xy[k]
        big = np.array([r in main for r in rows])
        for subset, size in ((rows[shown & big], 3.2), (rows[shown & ~big], 1.8)):
            if subset.size == 0:
                continue
            unstable = stable[subset] == 0
            if (~unstable).any():
                ax.plot(beta[subset[~unstable]], value[subset[~unstable]], ls="none",
                        marker=marker, ms=size, mfc=colour, mec=colour, mew=0.5, zorder=4)
            if unstable.any():
                ax.plot(beta[subset[unstable]], value[subset[unstable]], ls="none",
                        marker=marker, ms=size + 1.2, mfc="white", mec=colour, mew=0.8,
                        zorder=5)


def _finish(ax, views: list[BranchView], energy: str, colours, markers, tags=()) -> None:
    """Markers, arrows along the curves and the numbers of the pictured points.

    All need the final data-to-page mapping, hence the layout first. A number that would
    cover one already placed (files whose curves coincide) moves sideways.
    """
    fig = ax.figure
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)  # positions only: cheaper than a full draw
    for view, colour in zip(views, colours):
        beta = np.asarray(view.points["beta"], dtype=float)
        value = view.energy(energy)
        for seg in view.segments:
            rows = seg.rows[np.isfinite(value[seg.rows]) & np.isfinite(beta[seg.rows])]
            _arrows(ax, beta[rows], value[rows], seg.direction, colour)
    for view, colour, marker in zip(views, colours, markers):
        _markers(ax, view, energy, colour, marker)
    pt = ax.figure.dpi / 72.0
    placed: list[np.ndarray] = []
    for beta, value, text, colour, below in tags:
        if not (np.isfinite(beta) and np.isfinite(value)):
            continue
        anchor = ax.transData.transform((beta, value))
        dy = -6.0 if below else 6.0
        for dx in (0.0, 9.0, -9.0, 18.0, -18.0, 27.0, -27.0, 36.0):
            spot = anchor + pt * np.array([dx, dy])
            if all(np.hypot(*(spot - other)) > 8.5 * pt for other in placed):
                break
        placed.append(spot)
        ax.annotate(text, xy=(beta, value), xytext=(dx, dy), textcoords="offset points",
                    ha="center", va="top" if below else "bottom", fontsize=6,
                    color=colour, zorder=7,
                    bbox=dict(boxstyle="circle,pad=0.12", fc="white", ec=colour, lw=0.5),
                    arrowprops=None if dx == 0.0 else dict(arrowstyle="-", color=colour,
                                                           lw=0.4, shrinkA=0, shrinkB=1))


# ------------------------------------------------------------------------ shape pictures
def _body_box(grid: Grid, fields: list[np.ndarray], margin: float = 0.12):
    """(r_max, z_min, z_max) of the bodies' common box (phi > 0) in the meridian plane,
    padded, and not past the plotted field (of a mirrored grid: the unfolded one)."""
    r_hi, z_lo, z_hi = 0.0, math.inf, -math.inf
    r = z = None
    for u in fields:
        r, z, phi = mirrored_field(grid, np.asarray(u).reshape(grid.shape))
        inside = phi > 0.0
        if not inside.any():
            continue
        ri, zi = np.nonzero(inside)
        r_hi = max(r_hi, float(np.abs(r[ri]).max()))
        z_lo = min(z_lo, float(z[zi.min()]))
        z_hi = max(z_hi, float(z[zi.max()]))
    if r is None:
        return grid.r_max, grid.z[0], grid.z[-1]
    edge = (float(r[-1]) + 0.5 * grid.h, float(z[0]) - 0.5 * grid.h, float(z[-1]) + 0.5 * grid.h)
    if not math.isfinite(z_lo):
        return edge
    pad = margin * max(2 * r_hi, z_hi - z_lo) + grid.h
    return min(r_hi + pad, edge[0]), max(z_lo - pad, edge[1]), min(z_hi + pad, edge[2])


def _crop(ax, box) -> None:
    r_hi, z_lo, z_hi = box
    ax.set_xlim(-r_hi, r_hi)
    ax.set_ylim(z_lo, z_hi)


def _read_fields(path: Path, rows: list[int]) -> dict[int, np.ndarray]:
    from .storage import open_branch

    with open_branch(path) as f:
        return {row: f["phi"][row] for row in sorted(set(rows))}


def _tags_below(view: BranchView, energy: str) -> set:
    """Rows whose number goes under the point: ends of jumps reached from above, where a
    number on top would hide the connector's arrowhead."""
    value = view.energy(energy)
    return {rec["row_after"] for rec in view.jumps
            if value[rec["row_before"]] > value[rec["row_after"]]} | \
        {rec["row_before"] for rec in view.jumps
         if value[rec["row_before"]] < value[rec["row_after"]]}


def _representatives(view: BranchView, limit: int) -> list[int]:
    """Rows worth a thumbnail, in sweep order: the ends of the path, of the jumps and of
    the legs, as many as ``limit`` allows (see ``_spread_along_path``)."""
    return _spread_along_path(view, limit, fill=False)


def _spread_along_path(view: BranchView, count: int, fill: bool = True) -> list[int]:
    """``count`` points of the main path for a shape sequence, in sweep order.

    First the path's two ends, then both ends of the jumps, largest energy change first
    (the shapes a reader wants to compare, as the paper's Fig. 9), then the ends of the
    legs (where the sweep turned), as far as there is room; with ``fill``, the remaining
    places go, one at a time, to the middle of the longest stretch of beta travelled
    without a picture.
    """
    path = view.main_path
    if not path or count <= 0:
        return []
    beta = np.asarray(view.points["beta"], dtype=float)[path]
    W = view.energy("W")
    travel = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(beta)))])
    position = {}
    for k, row in enumerate(path):
        position.setdefault(row, k)
    chosen = {0, len(path) - 1} if count > 1 else {0}
    jumps = sorted(view.jumps, key=lambda rec: -abs(W[rec["row_before"]] - W[rec["row_after"]]))
    for rec in jumps:
        pair = {position[r] for r in (rec["row_before"], rec["row_after"]) if r in position}
        if len(chosen | pair) <= count:
            chosen |= pair
    for row in view.leg_ends:
        if row in position and len(chosen) < count:
            chosen.add(position[row])
    while fill and len(chosen) < min(count, len(path)):
        ordered = sorted(chosen)
        gaps = [(travel[b] - travel[a], a, b) for a, b in zip(ordered, ordered[1:]) if b - a > 1]
        if not gaps:
            break
        _, a, b = max(gaps)
        middle = 0.5 * (travel[a] + travel[b])
        inner = np.arange(a + 1, b)
        chosen.add(int(inner[np.argmin(np.abs(travel[inner] - middle))]))
    picked = []
    for k in sorted(chosen):
        if path[k] not in picked:
            picked.append(path[k])
    return picked


def _thumbnail(ax, grid: Grid, u: np.ndarray, box, colour, title: str) -> None:
    r, z, phi = mirrored_field(grid, np.asarray(u).reshape(grid.shape))
    ax.pcolormesh(r, z, phi.T, cmap="gray", vmin=-1.0, vmax=1.0, shading="nearest",
                  rasterized=True)
    if phi.max() > 0.0 > phi.min():
        ax.contour(r, z, phi.T, levels=[0.0], colors=[colour], linewidths=0.7)
    ax.set_aspect("equal")
    _crop(ax, box)
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_color(colour)
        spine.set_linewidth(0.8)
    ax.set_title(title, fontsize=6, pad=2, linespacing=1.1)


# ------------------------------------------------------------------------------ diagram
def plot_diagram(paths: list[Path], out: Path | None = None, energy: str = "W",
                 thumbnails: bool = True) -> list[Path]:
    """The energy landscape of every branch file in ``paths`` (the paper's Fig. 6).

    W (or, with ``energy="e"``, the reduced energy) against beta; a colour per file,
    solid legs sweep up and dashed ones down, arrows point the way each leg went,
    jumps are dotted connectors labelled with their beta and shapes. With thumbnails, a
    strip below shows the shape at the ends of each leg and each jump (numbered as in
    the diagram). Writes ``STEM.png`` and ``STEM.pdf`` and returns their paths.
    """
    if energy not in ENERGY_COLUMN:
        raise StorageError(f"energy must be 'W' or 'e', not {energy!r}")
    paths = [Path(p) for p in paths]
    views = _load_views(_collect(paths))
    if out is None:
        first = paths[0]
        out = first / "diagram" if first.is_dir() else first.with_name(first.stem + "-diagram")
    colours = [PALETTE[k % len(PALETTE)] for k in range(len(views))]
    markers = [MARKERS[(k // len(PALETTE)) % len(MARKERS)] for k in range(len(views))]

    per_row = 8
    strips = []
    if thumbnails:
        if len(views) > MAX_THUMBNAIL_ROWS:
            log.warning("thumbnails for the first %d of %d files only (a row each); "
                        "'vesicle plot-branch FILE' shows any one", MAX_THUMBNAIL_ROWS,
                        len(views))
        for view, colour in list(zip(views, colours))[:MAX_THUMBNAIL_ROWS]:
            # with many files, fewer pictures each keep the numbered tags readable
            rows = _representatives(view, per_row if len(views) <= 4 else 5)
            if rows:
                fields = _read_fields(view.branch.path, rows)
                box = _body_box(view.branch.grid, list(fields.values()))
                strips.append((view, colour, rows, fields, box))
    cell = FIGURE_WIDTH / per_row
    heights = [min(cell * (b[2] - b[1]) / (2 * b[0]), 1.1) + 0.32 for *_, b in strips]
    main_height = 3.4
    with plt.rc_context(PAPER_STYLE):
        fig = plt.figure(figsize=(FIGURE_WIDTH, main_height + 0.4 + sum(heights)),
                         layout="constrained")
        outer = fig.add_gridspec(1 + len(strips), per_row, height_ratios=[main_height, *heights])
        ax = fig.add_subplot(outer[0, :])
        # With several files, transition labels only crowd the curves: the tick marks
        # and the thumbnails say the same.
        _energy_axes(ax, views, energy, colours, markers, legend="figure",
                     label_transitions=len(views) == 1)
        number = 0
        tags = []
        for line, (view, colour, rows, fields, box) in enumerate(strips, start=1):
            pts, value = view.points, view.energy(energy)
            for col, row in enumerate(rows):
                number += 1
                tax = fig.add_subplot(outer[line, col])
                title = f"{number}: β = {pts['beta'][row]:.4f}\n{_shape_name(pts, row)}"
                _thumbnail(tax, view.branch.grid, fields[row], box, colour, title)
                if col == 0:
                    # rotated beside a row about 50 pt high: longer names get smaller
                    size = min(6.5, 110.0 / max(len(view.short), 1))
                    tax.set_ylabel(view.short, fontsize=size, color=colour, labelpad=2)
                tags.append((float(pts["beta"][row]), float(value[row]), str(number), colour,
                             row in _tags_below(view, energy)))
        _finish(ax, views, energy, colours, markers, tags)
        return _save(fig, Path(out))


# ------------------------------------------------------------------------------- branch
def plot_branch(file: Path, out: Path | None = None, shapes: int = 6) -> list[Path]:
    """One branch file as in the paper's Figs. 7-21: its energy against beta, a row of
    ``shapes`` density plots evenly spread along the sweep, and below them 3D views of
    the surfaces of revolution (Fig. 5), cut open so inner surfaces show."""
    from .storage import read_branch

    file = Path(file)
    if shapes < 1:
        raise StorageError(f"--shapes must be at least 1, not {shapes}")
    branch = read_branch(file)
    if len(branch) == 0:
        raise StorageError(f"{file}: no points yet; nothing to plot")
    view = branch_view(branch)
    view.label = branch.scene.name
    if out is None:
        out = file.with_suffix("")
    chosen = _spread_along_path(view, shapes)
    fields = _read_fields(file, chosen)
    grid = branch.grid
    box = _body_box(grid, list(fields.values()))
    count = len(chosen)
    # an inch a shape keeps titles apart; at least three places a row, so that one or
    # two shapes are not blown up (they sit in the middle)
    columns = max(count, 3)
    width = max(FIGURE_WIDTH, 1.0 * columns)
    cell = width / columns
    aspect = (box[2] - box[1]) / (2 * box[0])
    density_height = min(cell * aspect, 2.6) + 0.45
    pictures = surface_images(grid, [fields[row] for row in chosen]) if chosen else []
    picture_aspect = pictures[0].shape[0] / pictures[0].shape[1] if pictures else 1.0
    view_height = min(cell * picture_aspect, 2.6)
    colour = PALETTE[0]
    pts = branch.points
    with plt.rc_context(PAPER_STYLE):
        fig = plt.figure(figsize=(width, 2.9 + density_height + view_height),
                         layout="constrained")
        pad = 0.5 * (columns - count)
        ratios = [pad, *([1.0] * count), pad] if pad else [1.0] * count
        first = 1 if pad else 0
        grid_spec = fig.add_gridspec(3, len(ratios), width_ratios=ratios,
                                     height_ratios=[2.9, density_height, view_height])
        ax = fig.add_subplot(grid_spec[0, :])
        _energy_axes(ax, [view], "W", [colour], ["o"], legend="figure")
        model = branch.scene.model
        ax.set_title(f"{branch.scene.name}: volume α = {model.alpha:g}, ε = {model.eps:g}, "
                     f"κ = {model.kappa:g}, grid {grid.m}×{grid.n} (h = {grid.h:g})"
                     + (", mirrored in z" if getattr(grid, "mirror", False) else ""),
                     loc="left", fontsize=7.5)
        value = view.energy("W")
        below = _tags_below(view, "W")
        tags = []
        for k, row in enumerate(chosen):
            tags.append((float(pts["beta"][row]), float(value[row]), str(k + 1), "0.1",
                         row in below))
            dax = fig.add_subplot(grid_spec[1, first + k])
            unstable = " (unstable)" if pts["stable"][row] == 0 else ""
            title = (f"{k + 1}: β = {pts['beta'][row]:.4f}\n{_shape_name(pts, row)}{unstable}\n"
                     f"W = {pts['W'][row]:.3f}")
            density_axes(dax, grid, fields[row], title=title, colorbar=False, labels=(k == 0))
            dax.title.set_fontsize(6.5)
            _crop(dax, box)
            dax.tick_params(labelsize=6)
            if k:
                dax.set_yticklabels([])
            vax = fig.add_subplot(grid_spec[2, first + k])
            vax.imshow(pictures[k], interpolation="antialiased")
            vax.set_axis_off()
        _finish(ax, [view], "W", [colour], ["o"], tags)
        return _save(fig, Path(out))


# ---------------------------------------------------------------------------- 3D views
def meridian_profiles(loops: list[np.ndarray]) -> list[np.ndarray]:
    """The parts of the zero loops with r >= 0, each an (r, z) polyline.

    Revolved about the z axis they give the whole surface: a loop that crosses the axis
    (a ball, the outer wall of a shell) becomes an open arc from axis to axis, a loop
    off the axis (a torus's tube) stays closed.
    """
    pieces = []
    for loop in loops:
        loop = np.asarray(loop, dtype=float)
        r = loop[:, 0]
        if np.all(r > 0):
            pieces.append(np.vstack([loop, loop[:1]]))
            continue
        if np.all(r <= 0):
            continue
        loop = np.roll(loop, -int(np.argmax(r <= 0)), axis=0)
        n = len(loop)
        current = None
        for i in range(n):
            a, b = loop[i], loop[(i + 1) % n]
            if a[0] <= 0 < b[0] or a[0] > 0 >= b[0]:
                t = -a[0] / (b[0] - a[0])
                cross = a + t * (b - a)
                cross[0] = 0.0
                if current is None:
                    current = [cross, b] if b[0] > 0 else None
                else:
                    current.append(cross)
                    pieces.append(np.array(current))
                    current = None
            elif a[0] > 0 and b[0] > 0 and current is not None:
                current.append(b)
    return pieces


def _outward_normals(grid: Grid, u: np.ndarray, profile: np.ndarray) -> np.ndarray:
    """Unit normals (r, z) of each segment of ``profile`` pointing out of the body."""
    from scipy.interpolate import RegularGridInterpolator

    r, z, phi = mirrored_field(grid, np.asarray(u).reshape(grid.shape))
    sample = RegularGridInterpolator((r, z), phi, bounds_error=False, fill_value=-1.0)
    d = np.diff(profile, axis=0)
    normal = np.column_stack([d[:, 1], -d[:, 0]])
    normal /= np.maximum(np.hypot(normal[:, 0], normal[:, 1]), 1e-300)[:, None]
    mid = 0.5 * (profile[1:] + profile[:-1])
    step = 0.5 * grid.h * normal
    flip = sample(mid + step) > sample(mid - step)
    normal[flip] *= -1.0
    return normal


def _surface_extent(profiles) -> tuple[float, float]:
    r_max = max(float(p[:, 0].max()) for p in profiles)
    z_lo = min(float(p[:, 1].min()) for p in profiles)
    z_hi = max(float(p[:, 1].max()) for p in profiles)
    return r_max, max(0.5 * (z_hi - z_lo), 0.05 * r_max)


def surface_images(grid: Grid, fields: list[np.ndarray], colour: str = PALETTE[0],
                   pixels: int = 520) -> list[np.ndarray]:
    """3D views (``surface_axes``) of ``fields`` at one scale, as RGBA images cropped to
    the common box the surfaces cover.

    Rendered apart and pasted as images: a 3D axes keeps a square frame with wide
    margins whatever the shape, so flat or tall bodies come out tiny or clipped in a
    grid cell, and every redraw of the main figure would re-sort the facets.
    """
    extents = []
    for u in fields:
        loops, _ = zero_level_loops(grid, np.asarray(u).reshape(grid.shape))
        profiles = [p for p in meridian_profiles(loops) if len(p) >= 2]
        if profiles:
            extents.append(_surface_extent(profiles))
    extent = (max(e[0] for e in extents), max(e[1] for e in extents)) if extents else None
    images = []
    size = 3.0
    for u in fields:
        fig = plt.figure(figsize=(size, size), dpi=pixels / size)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0), projection="3d")
        surface_axes(ax, grid, u, colour=colour, zoom=1.0, extent=extent)
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba()).copy())
        plt.close(fig)
    ink = np.zeros(images[0].shape[:2], dtype=bool)
    for image in images:
        ink |= (image[..., :3] < 250).any(axis=-1)
    if not ink.any():
        return images
    rows, cols = np.nonzero(ink.any(axis=1))[0], np.nonzero(ink.any(axis=0))[0]
    pad = 4
    r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, ink.shape[0])
    c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, ink.shape[1])
    return [image[r0:r1, c0:c1] for image in images]


def surface_axes(ax, grid: Grid, u: np.ndarray, colour: str = PALETTE[0], cut: float = 90.0,
                 elev: float = 28.0, azim: float = -60.0, inner: str = PALETTE[4],
                 zoom: float = 1.35, extent: tuple[float, float] | None = None) -> None:
    """3D view of the surface of revolution {phi = 0}, a ``cut``-degree wedge facing the
    viewer removed so that inner walls and cavities show (as the paper's Fig. 5).
    ``extent`` = (radius, half height) of the box shown, for several shapes at one scale.

    The facets of all walls go into one collection so that mplot3d sorts them by depth
    together (separate surfaces are drawn whole, one over the other); the outside of
    the membrane is tinted ``colour``, its inside, seen through the cut, ``inner``.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    u = np.asarray(u).reshape(grid.shape)
    loops, _ = zero_level_loops(grid, u)
    profiles = [p for p in meridian_profiles(loops) if len(p) >= 2]
    ax.set_axis_off()
    if not profiles:
        ax.text2D(0.5, 0.5, "no interface", transform=ax.transAxes, ha="center", fontsize=6)
        return
    start = math.radians(azim + cut / 2)
    theta = np.linspace(start, start + math.radians(360.0 - cut), 55)
    tm = 0.5 * (theta[1:] + theta[:-1])
    e, a = math.radians(elev), math.radians(azim)
    viewer = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    le, la = math.radians(elev + 30.0), math.radians(azim - 50.0)
    light = np.array([math.cos(le) * math.cos(la), math.cos(le) * math.sin(la), math.sin(le)])
    outside, inside = np.array(to_rgb(colour)), np.array(to_rgb(inner))
    outside, inside = 0.55 * outside + 0.45, 0.55 * inside + 0.45
    z_lo = min(float(p[:, 1].min()) for p in profiles)
    z_hi = max(float(p[:, 1].max()) for p in profiles)
    z_mid = 0.5 * (z_lo + z_hi)
    polys, colours = [], []
    for prof in profiles:
        normal = _outward_normals(grid, u, prof)
        rr, zz = prof[:, 0], prof[:, 1] - z_mid
        X = np.outer(rr, np.cos(theta))
        Y = np.outer(rr, np.sin(theta))
        Z = np.outer(zz, np.ones_like(theta))
        quads = np.stack([
            np.stack([X[:-1, :-1], Y[:-1, :-1], Z[:-1, :-1]], -1),
            np.stack([X[1:, :-1], Y[1:, :-1], Z[1:, :-1]], -1),
            np.stack([X[1:, 1:], Y[1:, 1:], Z[1:, 1:]], -1),
            np.stack([X[:-1, 1:], Y[:-1, 1:], Z[:-1, 1:]], -1),
        ], axis=2)  # (segments, angles, 4, 3)
        n3 = np.stack([np.outer(normal[:, 0], np.cos(tm)), np.outer(normal[:, 0], np.sin(tm)),
                       np.outer(normal[:, 1], np.ones_like(tm))], -1)
        facing = n3 @ viewer
        # Seen from inside, the lit side is the inner one: light the normal toward the eye.
        n_eye = np.where((facing >= 0)[..., None], n3, -n3)
        shade = 0.35 + 0.65 * np.clip(n_eye @ light, 0.0, 1.0)
        base = np.where((facing >= 0)[..., None], outside, inside)
        colours.append((base * shade[..., None]).reshape(-1, 3))
        polys.append(quads.reshape(-1, 4, 3))
    collection = Poly3DCollection(np.concatenate(polys), facecolors=np.concatenate(colours),
                                  edgecolors="none", linewidths=0.0, antialiased=False)
    collection.set_rasterized(True)
    ax.add_collection3d(collection)
    r_max, half_z = extent or _surface_extent(profiles)
    ax.set_xlim(-r_max, r_max)
    ax.set_ylim(-r_max, r_max)
    ax.set_zlim(-half_z, half_z)
    ax.set_box_aspect((r_max, r_max, half_z), zoom=zoom)
    ax.set_proj_type("ortho")
    ax.view_init(elev=elev, azim=azim)
