#!/usr/bin/env python
"""The paper's Fig. 6 branches in 3D: which points are stable against every perturbation,
which only within the axisymmetric class (and through which azimuthal sector m they are
unstable), with pictures of the unstable eigenmodes (docs/stability-3d.md, section 12).

It reads the branch files of a sweep and judges their points by the sector analysis (m =
0..m_max): the verdicts the run recorded (``continuation.stability_3d: jumps``) are kept, and
``--sample`` more points per path (a leg's run of points on one branch) are judged here, each
re-checked until it is settled, resolved on a grid at h/eps <= 0.5 (``judge``: at h * 2/3,
then at the mesh the gauge asks for; ``--rechecks``, ``--max-unknowns``,
``--recheck-seconds``). ``--check-3d`` adds the Cartesian model's verdict of chosen points
(``check_3d``). For one point per file that is unstable through a sector m >= 1, the surface
deformed along its mode psi(r, z) cos(m theta) is drawn (matplotlib, PNG) and written for
ParaView (VTK PolyData with the displacement as point data).

    vesicle sweep --config paper-fig6 --workers 1 --set continuation.stability_3d=none \\
        --out runs/paper-fig6-3d
    python benchmarks/paper_3d.py runs/paper-fig6-3d [--sample 2] [--workers 1]
        [--out benchmarks/out/paper-3d.json] [--pictures docs/img/stability-3d] [--vtk DIR]
        [--rechecks 2] [--max-unknowns 120000] [--recheck-seconds 240]
        [--check-3d none|listed|unresolved|candidates|all] [--point NAME:ROW ...]
        [--max-3d-nodes 700000] [--only NAME ...] [--reuse EARLIER.json ...] [--doc]

Without the run's verdicts (``stability_3d: none``) a path's first and last points are
judged; ``--reuse`` takes unchanged files from earlier --out files (a later one first),
adding the 3D checks and pictures asked for now; ``--only`` judges the named files only.

``--doc`` rewrites the generated block ``paper-3d`` of docs/stability-3d.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from doctable import markdown_table, run_header, write_block  # noqa: E402

from vesicle.analysis import verdict_3d  # noqa: E402
from vesicle.continuation.start import problem_for  # noqa: E402
from vesicle.io.branch_reader import read_branch  # noqa: E402
from vesicle.models.phasefield.sector_stability import TRUSTED_H_OVER_EPS  # noqa: E402

DOC = ROOT / "docs" / "stability-3d.md"
PATH_KINDS = ("start", "step", "end")
AMPLITUDE = 0.08
"""Largest displacement of a drawn mode, as a fraction of the body's largest radius."""
MAX_UNKNOWNS = 120_000
"""The finest (r, z) grid a verdict is re-checked on, in nodes (a mirror grid counted whole,
as the analysis unfolds it): the 100 x 100 scenes' h * 2/3 (150 x 150; mirrored 150 x 301)
and one more step towards the mesh the gauge asks for fit, the cherry's 300 x 300 too."""
RECHECKS = 2
RECHECK_SECONDS = 240.0
"""Wall-clock budget of one re-check's relaxation (solver.max_seconds): a saddle near its
jump can crawl on the finer grid for many minutes (the cherry's round pot before its jump,
300 x 300, on the loaded machine); past the budget the verdict stays unresolved, saying so."""
"""Re-checks per verdict: at h * 2/3, then (if still unresolved) at the mesh ``suggest_h``
expects to resolve it, at least another factor 2/3 finer."""


# ----------------------------------------------------------------------- the verdicts
def sample_rows(branch, count: int) -> list[int]:
    """``count`` rows of each path (leg, branch number) not judged by the run; path rows
    are start, step and end points. Where the run judged the path's ends (stability_3d:
    jumps; labelled points and the last point before a jump) the rows are the middles of
    ``count`` equal parts of it, else its first and last points come first (where a branch
    begins after a jump and where it ends before one) and evenly spaced ones between."""
    pts = branch.points
    paths: dict[tuple[int, int], list[int]] = {}
    for i in range(len(branch)):
        if pts["kind"][i] in PATH_KINDS:
            paths.setdefault((int(pts["leg"][i]), int(pts["branch"][i])), []).append(i)
    chosen = []
    for rows in paths.values():
        free = [i for i in rows if pts["stable_3d"][i] == -1]
        if count <= 0 or not free:
            continue
        parts = min(count, len(free))
        if len(free) < len(rows):  # the run judged some: its ends
            picks = ((np.arange(parts) + 0.5) * len(free) / parts).astype(int)
        else:
            picks = np.linspace(0, len(free) - 1, parts).round().astype(int)
        chosen += [free[k] for k in sorted(set(picks))]
    return sorted(chosen)


def point_problem(branch, row: int):
    z_centre = branch.state(0).get("z_centre") or 0.0
    return problem_for(branch.scene, branch.grid, z_centre, beta=float(branch.points["beta"][row]))


def unknowns(grid, h: float) -> int:
    """Nodes of the analysis on ``grid``'s box at mesh ``h`` (a mirror grid unfolded)."""
    nodes = math.ceil(grid.r_max / h - 1e-9) * math.ceil(grid.z_length / h - 1e-9)
    return nodes * (2 if grid.mirror else 1)


def settled(analysis, eps: float) -> bool:
    """A verdict that needs no re-check: resolved (margin beyond twice the gauge, rigid modes
    clean) on a grid the resolution study trusts (h/eps <= TRUSTED_H_OVER_EPS)."""
    return analysis.resolved and analysis.h / eps <= TRUSTED_H_OVER_EPS + 1e-9


def refined_state(problem, u, weight: float, h: float, solver, topology):
    """((problem, state, area weight) relaxed on the same box at mesh ``h``, "") or (None, why
    not): verdict_3d.resolve_sectors's refinement step, which re-checks only unresolved
    verdicts; this one is also taken for a resolved verdict on an untrusted grid."""
    from vesicle.analysis.regrid import regrid
    from vesicle.geometry import shape_distance
    from vesicle.models.phasefield.grid import unfold
    from vesicle.models.phasefield.linear import Factorizer
    from vesicle.models.phasefield.solver import relax
    from vesicle.shapes.classify import classify

    grid, start = regrid(problem, u, problem.eps, h)
    sub = dataclasses.replace(problem, grid=grid)
    result = relax(sub, start, solver, newton_first=True, lam_area=weight,
                   factorizer=Factorizer(solver.linear_solver))
    where = f"the {grid.m}x{grid.n} grid"
    if not result.converged:
        return None, f"no convergence on {where} ({result.reason})"
    if classify(*unfold(grid, result.u)).topology != topology:
        return None, f"the state changed its topology on {where}"
    moved = shape_distance(grid.weights, problem.alpha, result.u, start)
    if moved >= verdict_3d.MOVED_LIMIT:
        return None, f"the state moved {moved:.3g} of the volume on {where}"
    return (sub, result.u, result.area_multiplier), ""


def level_record(analysis, grid, seconds: float) -> dict:
    """One level of a re-checked verdict, as JSON: its grid, margin, gauge, verdict, cost
    (seconds of the relaxation there and of the analysis)."""
    return {"grid": [grid.m, grid.n], "h_over_eps": analysis.h / analysis.eps,
            "margin": _finite(analysis.margin), "gauge": _finite(analysis.gauge),
            "resolved": bool(analysis.resolved), "stable_3d": bool(analysis.stable_3d),
            "unstable_sectors": [int(m) for m in analysis.unstable_sectors],
            "lowest": {str(sec.m): _finite(sec.lowest) for sec in analysis.sectors},
            "seconds": seconds}


def clear_sectors(level: dict) -> tuple[list[int], list[int]]:
    """(sectors whose lowest eigenvalue lies beyond GAUGE_SAFETY gauges of zero, the rest) at
    one level: an unresolved verdict may still be settled for every m >= 1, its one soft mode
    the axisymmetric m = 0 one of a nearby fold."""
    from vesicle.models.phasefield.sector_stability import GAUGE_SAFETY

    gauge = level["gauge"] if level["gauge"] is not None else math.inf
    clear, soft = [], []
    for m, value in sorted((level.get("lowest") or {}).items(), key=lambda kv: int(kv[0])):
        (clear if value is not None and abs(value) > GAUGE_SAFETY * gauge else soft).append(int(m))
    return clear, soft


def judge(branch, row: int, max_unknowns: int = MAX_UNKNOWNS, rechecks: int = RECHECKS,
          seconds: float = RECHECK_SECONDS):
    """(fields, mode, seconds, record) of one stored point: its sectors m = 0..m_max on the
    file's grid, re-checked while not ``settled`` (at h * 2/3, then at the mesh the gauge asks
    for, at most ``rechecks`` times and on at most ``max_unknowns`` nodes). The fields are the
    finest level's (stable_3d NOT_RESOLVED when it is unresolved); the mode is that level's
    unstable sector's softest eigenvector on the file's grid; ``record`` holds every level."""
    from vesicle.models.phasefield.azimuthal import penalty_area_weight
    from vesicle.models.phasefield.grid import unfold
    from vesicle.models.phasefield.sector_stability import analyse_sectors
    from vesicle.shapes.classify import classify

    started = time.perf_counter()
    problem, u = point_problem(branch, row), branch.phi(row)
    eps = problem.eps
    solver = dataclasses.replace(branch.scene.solver, max_seconds=seconds)
    options = dict(m_max=branch.scene.continuation.m_max, count=verdict_3d.POINT_COUNT, warn=False)
    weight = penalty_area_weight(problem, u)
    levels = [analyse_sectors(problem, u, weight, **options)]
    records = [level_record(levels[0], problem.grid, time.perf_counter() - started)]
    topology = classify(*unfold(problem.grid, u)).topology
    current, state, reason, grids = problem, u, "", [problem.grid]
    while not settled(levels[-1], eps) and len(levels) <= rechecks:
        h = current.grid.h * 2.0 / 3.0
        if len(levels) > 1:
            h = min(h, verdict_3d.suggest_h(levels))
        if unknowns(current.grid, h) > max_unknowns:
            reason = (f"the re-check at h/eps = {h / eps:.3g} needs {unknowns(current.grid, h)} "
                      f"nodes (--max-unknowns {max_unknowns})")
            break
        clock = time.perf_counter()
        refined, reason = refined_state(current, state, weight, h, solver, topology)
        if refined is None:
            break
        current, state, weight = refined
        levels.append(analyse_sectors(current, state, weight, **options))
        grids.append(current.grid)
        records.append(level_record(levels[-1], current.grid, time.perf_counter() - clock))
    finest = levels[-1]
    fields = verdict_3d.point_fields(verdict_3d.ResolvedVerdict(tuple(levels), tuple(grids),
                                                                state, None, reason))
    if fields["stable_3d"] == verdict_3d.NOT_RESOLVED:
        logging.warning("%s, point %d: unresolved at h/eps = %.3g (%s)", branch.name, row,
                        finest.h / eps, reason or "re-checks used up")
    m = fields["unstable_sector"]
    psi = levels[0].sector(m).softest if m >= 0 else None
    mode = None if psi is None else verdict_3d.folded(problem.grid, psi)
    return fields, mode, time.perf_counter() - started, {"levels": records, "reason": reason}


# ------------------------------------------------------------------ the 3D model's check
MAX_3D_NODES = 700_000
"""The largest Cartesian box a 3D check is run on (the m = 1 torus benchmark's 254 000 nodes
relaxed in 19 s; its spectrum took about a minute)."""
MARGIN_EPS = 2.0
"""Space kept around the body in the 3D box, in eps, beyond its extent (phi > -0.999)."""
H_3D_OVER_EPS = 0.6
"""The 3D check's mesh: the file's, or this times eps where that is coarser (the m = 1 torus
check ran at h/eps = 0.55; the cherry's h/eps = 0.5 would put a million nodes in its box)."""
CHECK_3D_COUNT = 3
"""Non-rigid eigenpairs of the 3D check: the verdict needs the lowest; two more show the gap."""


def check_3d(branch, row: int, max_nodes: int = MAX_3D_NODES, budget: float = 300.0,
             sector: int | None = None) -> dict:
    """The point's 3D verdict from the Cartesian model: the state embedded (cartesian_bridge,
    the box cropped to the body plus MARGIN_EPS eps, x periodic so that every sector's
    cos(m theta) fits, z periodic when that box fits ``max_nodes`` too, else mirrored: z-odd
    perturbations are then left out), relaxed there by Newton-Krylov (the rigid motions left
    out), and its lowest non-rigid eigenvalues by LOBPCG. With an even ``sector`` (the check
    of an instability the sector analysis found there) x is a mirror axis too: the quarter or
    eighth box holds cos(m theta) at half the cost. Stable when the lowest exceeds
    GAUGE_SAFETY times the largest rigid Rayleigh quotient (the 3D gauge), unstable when it
    lies that far below zero, else unresolved (-2), as the sector analysis judges; a state
    the relaxation did not bring to its tolerance, or (for "stable") a spectrum LOBPCG did not
    converge, is unresolved too."""
    from vesicle.continuation.cartesian_bridge import box_for, embed
    from vesicle.continuation.cartesian_bridge import point_problem as problem_of
    from vesicle.models.cartesian.relax import RelaxSettings, newton_krylov
    from vesicle.models.cartesian.stability import StabilitySettings, spectrum
    from vesicle.models.phasefield.sector_stability import GAUGE_SAFETY

    started = time.perf_counter()
    problem, u = problem_of(branch, row), branch.phi(row)
    margin, h = MARGIN_EPS * problem.eps, max(problem.grid.h, H_3D_OVER_EPS * problem.eps)
    for z_symmetry in ("periodic", "auto"):
        grid, _ = box_for(problem.grid, u, h=h, m=1 if sector is None else sector, margin=margin,
                          z_symmetry=z_symmetry)
        nodes = int(np.prod(grid.shape))
        if nodes <= max_nodes:
            break
    out = {"shape": list(grid.shape), "symmetry": list(grid.symmetry), "nodes": nodes,
           "h_over_eps": grid.h / problem.eps, "sector": sector}
    if nodes > max_nodes:
        return {**out, "stable_3d": verdict_3d.NOT_COMPUTED,
                "reason": f"{nodes} nodes (--max-3d-nodes {max_nodes})"}
    placed = embed(problem, u, mode=np.zeros(problem.grid.shape), m=1 if sector is None else sector,
                   h=h, margin=margin, z_symmetry=z_symmetry)
    model = placed.model
    settings = RelaxSettings(tolerance=1e-5, max_iterations=100, krylov_maxiter=600,
                             max_seconds=budget, deflation=24, ritz=8)
    relaxed = newton_krylov(model, placed.x, settings)
    clock = time.perf_counter()
    found = spectrum(model, relaxed.x, StabilitySettings(count=CHECK_3D_COUNT, max_iterations=300))
    free = [float(v) for v in found.free_values]
    gauge = max((abs(v) for v in found.rigid_rayleigh.values()), default=0.0)
    lowest = free[0] if free else math.nan
    # LOBPCG's Ritz values bound the eigenvalues from above: a negative one proves an
    # instability even when it stopped at its cap, a positive one proves nothing then
    unstable = lowest < -GAUGE_SAFETY * gauge
    stable = lowest > GAUGE_SAFETY * gauge and found.converged
    resolved = relaxed.converged and (unstable or stable)
    why = ("" if resolved else "the 3D relaxation did not converge" if not relaxed.converged
           else "LOBPCG stopped at its cap (its values bound the eigenvalues from above)"
           if not found.converged and lowest > 0.0 else "the lowest within 2 gauges of zero")
    out.update(w_3d=float(model.parts(relaxed.x).bending), w_2d=float(problem.parts(u).bending),
               converged=bool(relaxed.converged), iterations=relaxed.iterations,
               relax_seconds=relaxed.seconds, spectrum_seconds=time.perf_counter() - clock,
               spectrum_converged=bool(found.converged), lowest=free, morse=found.morse_index(),
               rigid={k: float(v) for k, v in found.rigid_rayleigh.items()}, gauge=gauge,
               stable_3d=(int(lowest > 0.0) if resolved else verdict_3d.NOT_RESOLVED),
               reason=why,
               seconds=time.perf_counter() - started)
    logging.warning("%s, point %d in 3D (%s, %d nodes): lowest %s, gauge %.3g, %.0f s",
                    branch.name, row, "x".join(map(str, grid.shape)), nodes,
                    ", ".join(f"{v:.4g}" for v in free), gauge, out["seconds"])
    return out


def add_3d_checks(branch, entries, which: str, max_nodes: int = MAX_3D_NODES,
                  listed=()) -> int:
    """``check_3d`` of every entry ``wants_3d`` picks that has none yet; returns how many."""
    made = 0
    for entry in entries:
        if wants_3d(entry, which, listed) and "check_3d" not in entry:
            m = entry["unstable_sector"] if entry["stable_3d"] == 0 else None
            entry["check_3d"] = check_3d(branch, entry["row"], max_nodes, sector=m)
            made += 1
    return made


def wants_3d(entry: dict, which: str, listed=()) -> bool:
    """Whether a judged point gets the 3D check: ``which`` is none, listed (its row is in
    ``listed``), unresolved (the verdicts 2D left unresolved), candidates (those and the ones
    unstable through m >= 1) or all."""
    if which == "all":
        return True
    if which == "listed":
        return entry["row"] in listed
    unresolved = entry["stable_3d"] == verdict_3d.NOT_RESOLVED
    if which == "unresolved":
        return unresolved
    return which == "candidates" and (unresolved or (entry["stable_3d"] == 0
                                                     and entry["unstable_sector"] >= 1))


def point_entry(branch, row: int, fields: dict, source: str, seconds=None,
                record: dict | None = None) -> dict:
    pts = branch.points
    return {"row": row, "kind": str(pts["kind"][row]), "type": str(pts["type"][row]),
            "leg": int(pts["leg"][row]), "branch": int(pts["branch"][row]),
            "beta": float(pts["beta"][row]), "shape": str(pts["shape"][row]),
            "reduced_energy": float(pts["reduced_energy"][row]),
            "reduced_volume": float(pts["reduced_volume"][row]),
            "stable": int(pts["stable"][row]), "source": source, "seconds": seconds,
            **(record or {"levels": [], "reason": ""}),
            **{k: (_finite(v) if k == "gauge_3d" else int(v)) for k, v in fields.items()
               if k != "mode_3d"}}


def _finite(value) -> float | None:
    """A gauge as JSON allows it: None where there was none (NaN: no rigid mode resolved)."""
    value = float(value)
    return value if math.isfinite(value) else None


def analyse_file(path: str, sample: int, pictures: str | None, vtk: str | None,
                 max_unknowns: int = MAX_UNKNOWNS, rechecks: int = RECHECKS,
                 which_3d: str = "none", max_3d_nodes: int = MAX_3D_NODES,
                 recheck_seconds: float = RECHECK_SECONDS, listed=()) -> dict:
    """Every judged point of one branch file, and the picture of one unstable mode."""
    logging.basicConfig(level=logging.WARNING)
    started = time.perf_counter()
    branch = read_branch(path)
    pts = branch.points
    entries, modes = [], {}
    for row in np.flatnonzero(np.asarray(pts["stable_3d"]) != -1):
        fields = {k: pts[k][row] for k in ("stable_3d", "unstable_sector", "morse_3d",
                                           "gauge_3d")}
        entries.append(point_entry(branch, int(row), fields, "run"))
    for row in sample_rows(branch, sample):
        fields, modes[row], seconds, record = judge(branch, row, max_unknowns, rechecks,
                                                    recheck_seconds)
        entries.append(point_entry(branch, row, fields, "script", seconds, record))
        logging.warning("%s, point %d: stable_3d %d after %d re-checks, %.0f s", branch.name, row,
                        fields["stable_3d"], len(record["levels"]) - 1, seconds)
    entries.sort(key=lambda e: e["row"])
    add_3d_checks(branch, entries, which_3d, max_3d_nodes, listed)
    drawn = None
    if pictures or vtk:
        drawn = draw_one(branch, entries, pictures, vtk, modes)
    return {"file": str(path), "name": branch.name, "grid": [branch.grid.m, branch.grid.n],
            "h_over_eps": branch.grid.h / branch.scene.model.eps,
            "mirror": bool(branch.grid.mirror), "points": entries, "drawn": drawn,
            "count": len(branch), "max_unknowns": max_unknowns, "max_rechecks": rechecks,
            "seconds": time.perf_counter() - started}


# ----------------------------------------------------------------------- the pictures
def mode_choice(entries) -> dict | None:
    """The point to draw: stable among axisymmetric shapes but unstable through m >= 1
    (the lowest such beta), else any point unstable through m >= 1."""
    candidates = [e for e in entries if e["stable_3d"] == 0 and e["unstable_sector"] >= 1]
    only_axisymmetric = [e for e in candidates if e["stable"] == 1]
    pool = only_axisymmetric or candidates
    return min(pool, key=lambda e: e["beta"]) if pool else None


def deformed_surface(branch, row: int, psi: np.ndarray, m: int):
    """(surface, displacement): the membrane of point ``row`` and its outward displacement
    s = A psi / |grad phi| cos(m theta) along the normal (the zero level set of
    phi + t psi cos(m theta) to first order in t), A scaled to AMPLITUDE of the body
    (``vesicle.plotting.surface3d.mode_displacement``, what plot-branch --view 3d draws)."""
    from vesicle.plotting.surface3d import mode_displacement
    from vesicle.shapes.surface import state_surface

    grid, u = branch.grid, branch.phi(row)
    surface = state_surface(grid, u, segments=96)
    return surface, mode_displacement(grid, u, surface, psi, m, AMPLITUDE)


def sector_mode(branch, row: int, m: int) -> np.ndarray | None:
    """The softest eigenvector of sector ``m`` at point ``row`` on the file's grid (one
    sector's analysis: what a reused verdict did not keep)."""
    from vesicle.models.phasefield.azimuthal import penalty_area_weight
    from vesicle.models.phasefield.sector_stability import analyse_sectors

    problem, u = point_problem(branch, row), branch.phi(row)
    analysis = analyse_sectors(problem, u, penalty_area_weight(problem, u), m_max=m, count=2,
                               m_min=min(m, 1), warn=False)  # m_min is 0 or 1
    psi = analysis.sector(m).softest
    return None if psi is None else verdict_3d.folded(problem.grid, psi)


def stored_mode(branch, row: int) -> np.ndarray | None:
    """The unstable sector's eigenvector the run stored for ``row`` (arclength files keep it
    in /modes, ``points.mode_3d``), or None."""
    index = int(branch.points["mode_3d"][row]) if "mode_3d" in branch.points else -1
    if index < 0 or branch.vectors is None:
        return None
    return branch.vectors("modes", index)


def draw_one(branch, entries, pictures: str | None, vtk: str | None,
             modes: dict | None = None) -> dict | None:
    chosen = mode_choice(entries)
    if chosen is None:
        return None
    row, m = chosen["row"], chosen["unstable_sector"]
    psi = stored_mode(branch, row)
    if psi is None:  # natural runs store no modes: the one judged here, or the sector again
        psi = (modes or {}).get(row)
    if psi is None:
        psi = sector_mode(branch, row, m)
    if psi is None:
        return None
    surface, shift = deformed_surface(branch, row, psi, m)
    moved = surface.points + shift[:, None] * surface.point_data["Normals"]
    name = f"{branch.name}-point{row}-m{m}"
    out = {"row": row, "m": m, "beta": chosen["beta"], "shape": chosen["shape"]}
    if vtk:
        from vesicle.io.vtk import write_polydata

        path = write_polydata(Path(vtk) / f"{name}.vtp", moved, surface.triangles,
                              {"displacement": shift, "Normals": surface.point_data["Normals"]})
        out["vtk"] = str(path)
    if pictures:
        out["picture"] = str(draw_picture(Path(pictures) / f"{name}.png", surface, moved, shift,
                                          f"{branch.name}: point {row}, beta = "
                                          f"{chosen['beta']:.4g} ({chosen['shape']}), "
                                          f"unstable sector m = {m}"))
    return out


def draw_picture(path: Path, surface, moved, shift, title: str) -> Path:
    """Three panels: the deformed surface in 3D coloured by the outward displacement, and
    its sections in the planes y = 0 (theta = 0, pi) and x = 0 (theta = +-pi/2) over the
    equilibrium's (grey): the sections show the deformation where the 3D view hides it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm

    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(11.0, 4.0))
    centre = 0.5 * (moved.max(axis=0) + moved.min(axis=0))
    half = 0.52 * float(np.max(moved.max(axis=0) - moved.min(axis=0)))
    largest = max(float(np.max(np.abs(shift))), 1e-300)
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    faces = cm.coolwarm(0.5 + 0.5 * shift[surface.triangles].mean(axis=1) / largest)
    ax.plot_trisurf(*moved.T, triangles=surface.triangles, linewidth=0.0,
                    antialiased=True).set_facecolor(faces)
    ax.set(xlim=centre[0] + np.array([-half, half]), ylim=centre[1] + np.array([-half, half]),
           zlim=centre[2] + np.array([-half, half]))
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    ax.set_axis_off()
    ax.set_title("deformed (red: outward)", fontsize=9)
    theta = np.arctan2(surface.points[:, 1], surface.points[:, 0])
    for k, (axis, label) in enumerate(((0, "section y = 0 (x, z)"), (1, "section x = 0 (y, z)"))):
        ax = fig.add_subplot(1, 3, k + 2)
        on = np.abs(np.sin(theta - axis * np.pi / 2)) < 1e-9  # the plane's two half-rings
        on |= np.hypot(surface.points[:, 0], surface.points[:, 1]) < 1e-12
        for points, colour in ((surface.points, "0.6"), (moved, "C3")):
            ax.plot(points[on, axis], points[on, 2], ".", ms=1.6, color=colour)
        ax.set_aspect("equal")
        ax.set_title(label + ": grey equilibrium, red deformed", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------- tables
def runs(entries):
    """Consecutive judged points (in row order) with the same branch, shape and verdicts."""
    groups = []
    for e in entries:
        key = (e["leg"], e["branch"], e["shape"], e["stable"], e["stable_3d"],
               e["unstable_sector"])
        if groups and groups[-1]["key"] == key:
            groups[-1]["points"].append(e)
        else:
            groups.append({"key": key, "points": [e]})
    return groups


def verdict_text(stable: int, stable_3d: int, sector: int, level: dict | None = None) -> str:
    if stable_3d == 1:
        return "**stable in 3D**"
    if stable_3d == -2:
        clear, soft = clear_sectors(level) if level else ([], [])
        if level and soft == [0] and all(level["lowest"][str(m)] > 0.0 for m in clear):
            return ("unresolved in m = 0 only (lowest "
                    f"{level['lowest']['0']:.3g}); stable through m = 1..{max(clear)}")
        return "unresolved"
    if sector == 0:
        return "unstable (m = 0" + (", z-odd: the mirror hid it)" if stable == 1 else ")")
    only = "stable only among axisymmetric shapes; " if stable in (1, -1) else ""
    return f"{only}unstable through m = {sector}"


def model_3d_text(points) -> str:
    """The 3D model's verdicts of ``points`` (those checked): stable / unstable (its Morse
    index) / unresolved, the lowest eigenvalue and the gauge, the box and its cost."""
    texts = []
    for p in points:
        c = p.get("check_3d")
        if not c:
            continue
        if c["stable_3d"] == verdict_3d.NOT_COMPUTED:
            texts.append(f"not run ({c['reason']})")
            continue
        word = {1: "stable", 0: f"unstable (index {c['morse']})",
                -2: f"unresolved ({c.get('reason') or 'within 2 gauges'})"}[c["stable_3d"]]
        lowest = c["lowest"][0] if c["lowest"] else float("nan")
        texts.append(f"{word}: lowest {lowest:.3g}, gauge {c['gauge']:.2g} "
                     f"({'x'.join(map(str, c['shape']))}, {c['nodes']} nodes, "
                     f"{c['seconds']:.0f} s)")
    return "; ".join(texts) or "-"


def settled_record(point: dict) -> bool:
    """A judged point's verdict is ``settled`` at its finest level (a run's: taken as it is)."""
    levels = point.get("levels") or []
    return not levels or (levels[-1]["resolved"]
                          and levels[-1]["h_over_eps"] <= TRUSTED_H_OVER_EPS + 1e-9)


def rechecks_of(point: dict) -> int:
    return max(len(point.get("levels") or []) - 1, 0)


def checked_at(points) -> str:
    """The h/eps of the finest level of ``points``' verdicts ("-": read from the run)."""
    values = sorted({round(p["levels"][-1]["h_over_eps"], 2) for p in points if p.get("levels")})
    if not values:
        return "-"
    return f"{values[0]:.2f}" if len(values) == 1 else f"{values[0]:.2f} to {values[-1]:.2f}"


def doc_table(files) -> str:
    rows = []
    for f in files:
        for group in runs(f["points"]):
            pts = group["points"]
            beta = (f"{pts[0]['beta']:.4g}" if len(pts) == 1 else
                    f"{pts[0]['beta']:.4g} to {pts[-1]['beta']:.4g}")
            labels = ", ".join(sorted({p["type"] for p in pts if p["type"]}))
            e = pts[0]
            stable = {1: "yes", 0: "no", -1: "-"}[e["stable"]]
            gauges = [p["gauge_3d"] for p in pts if p["gauge_3d"] is not None]
            verdict = verdict_text(e["stable"], e["stable_3d"], e["unstable_sector"],
                                   (e.get("levels") or [None])[-1])
            if e["stable_3d"] in (0, 1) and any(not settled_record(p) for p in pts):
                verdict += " (on the file's grid only: the re-check failed)"
            rows.append([f["name"], e["leg"] + 1, e["branch"], beta, len(pts), labels or "",
                         e["shape"], stable, verdict,
                         max(rechecks_of(p) for p in pts), checked_at(pts),
                         max(p["morse_3d"] for p in pts),
                         f"{max(gauges):.3g}" if gauges else "-", model_3d_text(pts)])
    return markdown_table(["scene", "leg", "branch", "beta", "points", "labels", "shape",
                           "stable (m = 0)", "3D (sectors)", "re-checks", "checked at h/eps",
                           "morse_3d (max)", "gauge (max)", "3D model"], rows)


def summary_table(files) -> str:
    rows = []
    for f in files:
        pts = f["points"]
        counts = {v: sum(p["stable_3d"] == v for p in pts) for v in (1, 0, -2)}
        sectors = sorted({p["unstable_sector"] for p in pts if p["stable_3d"] == 0})
        only = sum(p["stable_3d"] == 0 and p["unstable_sector"] >= 1 and p["stable"] != 0
                   for p in pts)
        grid = f"{f['grid'][0]} x {f['grid'][1]}" + (" (mirror)" if f["mirror"] else "")
        rows.append([f["name"], grid, f"{f['h_over_eps']:.2f}",
                     sum(rechecks_of(p) for p in pts), checked_at(pts), len(pts), counts[1],
                     counts[0], only, ", ".join(map(str, sectors)) or "-", unresolved_count(pts)])
    return markdown_table(["scene", "grid", "h/eps", "re-checks", "checked at h/eps",
                           "points judged", "stable in 3D", "unstable", "of which stable "
                           "among axisymmetric shapes", "sectors", "unresolved"], rows)


def m0_only(point: dict) -> bool:
    """An unresolved verdict whose every sector m >= 1 is stable beyond its gauge."""
    return point["stable_3d"] == -2 and bool(point.get("levels")) and \
        verdict_text(point["stable"], -2, -1, point["levels"][-1]).startswith("unresolved in m = 0")


def unresolved_count(points) -> str:
    total = sum(p["stable_3d"] == -2 for p in points)
    only = sum(m0_only(p) for p in points)
    return f"{total} ({only} in m = 0 only)" if only else str(total)


def unresolved_text(files) -> str:
    """Why each verdict left unresolved is: the finest grid tried and what stopped there."""
    lines = [f"* {f['name']}, point {p['row']} (beta = {p['beta']:.4g}): unresolved at h/eps = "
             f"{p['levels'][-1]['h_over_eps']:.2f}, margin {p['levels'][-1]['margin']:.3g}, "
             f"gauge {p['levels'][-1]['gauge'] if p['levels'][-1]['gauge'] is not None else float('nan'):.3g}; "
             f"{p.get('reason') or 're-checks used up'}"
             for f in files for p in f["points"] if p["stable_3d"] == -2 and p.get("levels")]
    return "\n".join(lines)


def timing_text(files, workers: int) -> str:
    """The wall time of this script and the cost of a verdict judged here: the analysis on
    the file's grid, and each re-check (a relaxation on the finer grid and its analysis)."""
    judged = [p for f in files for p in f["points"] if p["seconds"] is not None]
    total = sum(f["seconds"] for f in files)
    text = (f"Wall time {total:.0f} s summed over the files ({workers} worker"
            f"{'s' if workers > 1 else ''}): {len(judged)} verdicts judged here")
    if judged:
        first = [p["levels"][0]["seconds"] for p in judged if p.get("levels")]
        again = [lv["seconds"] for p in judged for lv in (p.get("levels") or [])[1:]]
        text += (f", {sum(p['seconds'] for p in judged) / len(judged):.1f} s per verdict"
                 + (f" (the file's grid {sum(first) / len(first):.1f} s" if first else "")
                 + (f", {len(again)} re-checks of {sum(again) / len(again):.1f} s each "
                    f"(at most {max(again):.0f} s))" if again else ")"))
    checks = [p["check_3d"] for f in files for p in f["points"]
              if p.get("check_3d") and p["check_3d"]["stable_3d"] != verdict_3d.NOT_COMPUTED]
    if checks:
        nodes = sorted(c["nodes"] for c in checks)
        text += (f"; {len(checks)} 3D checks of {sum(c['seconds'] for c in checks) / len(checks):.0f} s "
                 f"each (relaxation {sum(c['relax_seconds'] for c in checks) / len(checks):.0f} s, "
                 f"spectrum {sum(c['spectrum_seconds'] for c in checks) / len(checks):.0f} s; "
                 f"{nodes[0]} to {nodes[-1]} nodes)")
    return text + ", the modes drawn."


def pictures_text(files) -> str:
    lines = []
    for f in files:
        d = f.get("drawn")
        if d and d.get("picture"):
            rel = os.path.relpath(d["picture"], DOC.parent)
            lines.append(f"![{f['name']}, point {d['row']}, m = {d['m']}]({rel})")
    return "\n\n".join(lines)


# -------------------------------------------------------------------------------- main
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="a sweep's folder of branch files")
    parser.add_argument("--sample", type=int, default=3,
                        help="more points judged per path (default 3)")
    parser.add_argument("--workers", type=int, default=1, help="files analysed in parallel")
    parser.add_argument("--out", type=Path, help="write every verdict as JSON")
    parser.add_argument("--pictures", type=str, help="folder for the PNG pictures")
    parser.add_argument("--vtk", type=str, help="folder for the VTK surfaces (ParaView)")
    parser.add_argument("--doc", action="store_true", help="rewrite the block in "
                        "docs/stability-3d.md")
    parser.add_argument("--max-unknowns", type=int, default=MAX_UNKNOWNS,
                        help="re-check a verdict only on grids of at most this many nodes "
                             f"(a mirror grid unfolded; default {MAX_UNKNOWNS})")
    parser.add_argument("--rechecks", type=int, default=RECHECKS,
                        help=f"re-checks per verdict at most (default {RECHECKS})")
    parser.add_argument("--recheck-seconds", type=float, default=RECHECK_SECONDS,
                        help="wall-clock budget of one re-check's relaxation (default "
                             f"{RECHECK_SECONDS:g} s)")
    parser.add_argument("--check-3d", choices=("none", "listed", "unresolved", "candidates",
                                               "all"),
                        default="none", help="the 3D model's check of the --point points, of "
                        "the points 2D left unresolved, of those and the ones unstable through "
                        "m >= 1, or of all")
    parser.add_argument("--point", action="append", default=[], metavar="NAME:ROW",
                        help="a point for --check-3d listed (repeatable)")
    parser.add_argument("--max-3d-nodes", type=int, default=MAX_3D_NODES,
                        help=f"the largest 3D box checked (default {MAX_3D_NODES})")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="judge only these files (FOLDER/NAME.h5; repeatable); the "
                             "others only as --reuse holds them")
    parser.add_argument("--reuse", type=Path, action="append", default=[],
                        help="an earlier --out JSON: files it judged (same path, same number of "
                             "points) are taken from it; repeatable, a later one's file first")
    parser.add_argument("--quick", action="store_true", help="one sampled point per path")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    given = argv if argv is not None else sys.argv[1:]
    command = "python benchmarks/paper_3d.py " + " ".join(str(a) for a in given)
    load_start = os.getloadavg()
    files = sorted(str(p) for p in args.folder.glob("*.h5"))
    missing = [name for name in args.only if str(args.folder / f"{name}.h5") not in files]
    if missing:
        raise SystemExit(f"--only: no {', '.join(missing)} in {args.folder}")
    busy = [f for f in files if Path(f + ".lock").exists()]  # a run is still writing it
    if busy:
        logging.warning("skipped, still being written (a .lock beside it): %s", ", ".join(busy))
        files = [f for f in files if f not in busy]
    if not files:
        raise SystemExit(f"{args.folder}: no branch files")
    sample = 1 if args.quick else args.sample
    done = {}
    for earlier in args.reuse:
        done.update(reusable(earlier, files))
    listed: dict[str, set] = {}
    for point in args.point:
        name, _, row = point.rpartition(":")
        if not name or not row.isdigit():
            raise SystemExit(f"--point: NAME:ROW, got {point!r}")
        listed.setdefault(str(args.folder / f"{name}.h5"), set()).add(int(row))
    chosen = [str(args.folder / f"{name}.h5") for name in args.only] or files
    jobs = [(f, sample, args.pictures, args.vtk, args.max_unknowns, args.rechecks,
             args.check_3d, args.max_3d_nodes, args.recheck_seconds, listed.get(f, ()))
            for f in chosen if f not in done]
    for name in chosen:  # an earlier file's verdicts, with the 3D checks and pictures asked now
        if name not in done:
            continue
        started, earlier, work = time.perf_counter(), done[name], 0
        if args.check_3d != "none":
            work += add_3d_checks(read_branch(name), earlier["points"], args.check_3d,
                                  args.max_3d_nodes, listed.get(name, ()))
        if (args.pictures or args.vtk) and not earlier.get("drawn"):
            earlier["drawn"] = draw_one(read_branch(name), earlier["points"], args.pictures,
                                        args.vtk)
            work += earlier["drawn"] is not None
        if work:
            earlier["seconds"] += time.perf_counter() - started
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            fresh = list(pool.map(analyse_file, *zip(*jobs))) if jobs else []
    else:
        fresh = [analyse_file(*job) for job in jobs]
    results = sorted([*done.values(), *fresh], key=lambda f: f["file"])
    report = {"command": command, "files": results, "load": [load_start, os.getloadavg()]}
    summary, table = summary_table(results), doc_table(results)
    summary += "\n\n" + timing_text(results, args.workers)
    unresolved = unresolved_text(results)
    if unresolved:
        summary += "\n\nLeft unresolved:\n\n" + unresolved
    print(summary + "\n\n" + table)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1, default=_plain, allow_nan=False))
    if args.doc:
        header = run_header(command.replace(" --doc", ""), load_start, os.getloadavg())
        body = "\n\n".join(part for part in (summary, table, pictures_text(results)) if part)
        write_block(DOC, "paper-3d", body, header)
    return 0


def reusable(path: Path, files) -> dict:
    """The results of an earlier run (its --out) for the ``files`` that have not changed
    since: same path, same number of points."""
    if not path.exists():
        return {}
    earlier = {f["file"]: f for f in json.loads(path.read_text())["files"]}
    kept = {}
    for name in files:
        if name in earlier and earlier[name].get("count") == len(read_branch(name)):
            kept[name] = earlier[name]
    return kept


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"not JSON: {value!r}")


if __name__ == "__main__":
    raise SystemExit(main())
