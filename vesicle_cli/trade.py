"""The trade between speed and accuracy, measured (``vesicle trade``, docs/trade.md).

A study is a fixed set of scenes (sphere, torus, pancake, gourd, a stomatocyte), each
solved from its seed over interface widths eps and grids h = (h/eps) eps, and, at a
few of those points, with the options of the solver and domain switched one at a time
(``domain.auto``, ``domain.mirror``, ``domain.mirror_check``, ``solver.active_set``,
``solver.tolerance``). Every run is a fresh subprocess, so that its peak memory is its
own and nothing it leaves behind (caches, PARDISO's analysis) helps the next one; the
numba cache is warmed by one throw-away run before the first timed one.

Errors are measured against the sharp limit. For the sphere (area free) it is known:
e = 1, v = 1. For the others the tool computes it: the scene at several eps, each on
three grids, fitted by least squares to

    e(eps, h) = e0 + a2 eps^2 + a3 eps^3 + b (h/eps)^2 + c (h/eps)^4 + d h^2

(``extrapolate``; docs/trade.md shows the form on the sphere, where e0 = 1 is known,
and on the Clifford torus, whose sharp e = pi/2 is also known). The reference reduced
volume is the target v0 = 6 sqrt(pi) alpha / beta^(3/2), which the level-set v of the
same fit must reproduce (a check of the fit, reported).

``sharp_limit`` does the same for one converged point with three extra warm-started
solves; ``vesicle continue`` records it per point (``continuation.sharp_limit``).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import apply_overrides, load_scene, read_yaml
from .errors import ConfigError, VesicleError
from .settings import load_into, setting
from .sharp import TERMS, Fit, extrapolate, sharp_limit

log = logging.getLogger(__name__)

CHILD_MARKER = "VESICLE-TRADE-RESULT "


# =============================================================================== config
@dataclass(frozen=True)
class GridPoint:
    """One (eps, h/eps) of a scene: the grid is h = h_over_eps * eps."""

    eps: float = setting(doc="interface width", exclusive_minimum=0.0)
    h_over_eps: float = setting(doc="mesh size over eps", exclusive_minimum=0.0, maximum=2.0)


@dataclass(frozen=True)
class Variant:
    """A change of options, run at a scene's ``variants_at`` points against the base."""

    name: str = setting(doc="label of the variant (CSV column ``variant``, plot labels)")
    set: tuple[str, ...] = setting(default_factory=tuple,
                                   doc="scene overrides KEY=VALUE applied on top of the base")
    symmetric_only: bool = setting(False, "only for z-symmetric scenes (the mirror options)")
    unmirror: bool = setting(False, "solve the whole body: mirror off, domain and grid doubled "
                                    "in z (the speed-up of domain.mirror)")
    doc: str = setting("", "what the variant measures (for the report)")


@dataclass(frozen=True)
class SceneStudy:
    """A scene of the study: a scene file, its base options and where it is run."""

    name: str = setting(doc="name of the scene in the study (CSV column ``scene``)")
    config: str = setting(doc="scene YAML (relative to the working directory)")
    set: tuple[str, ...] = setting(default_factory=tuple,
                                   doc="base overrides KEY=VALUE (the options every run has)")
    symmetric: bool = setting(False, "the shape is z-symmetric: the mirror variants apply")
    shape: str | None = setting(None, "class the solution must have (classify); null: any")
    exact_e: float | None = setting(None, "known sharp-limit e (errors are measured against it)")
    exact_v: float | None = setting(None, "known sharp-limit v (default: 6 sqrt(pi) alpha / "
                                          "beta^1.5, the target of the constraints)")
    check_e: float | None = setting(None, "a known sharp e the fit is compared with (errors "
                                          "are still measured against the fit)")
    eps: tuple[float, ...] = setting(default_factory=tuple, doc="eps of the main grid")
    h_over_eps: tuple[float, ...] = setting(default_factory=tuple,
                                            doc="h/eps of the main grid (default: study's)")
    reference_eps: tuple[float, ...] = setting(default_factory=tuple,
                                               doc="eps of the reference fit (default: eps)")
    variants_at: tuple[GridPoint, ...] = setting(default_factory=tuple,
                                                 doc="points at which the variants run")
    sharp_at: tuple[GridPoint, ...] = setting(default_factory=tuple,
                                              doc="points at which sharp_limit is measured")
    quick_eps: tuple[float, ...] = setting(default_factory=tuple,
                                           doc="eps used with --quick (coarse)")
    step: float = setting(0.05, "beta step of the warm-started 'next point' timing",
                          exclusive_minimum=0.0)

    def validate(self, path: str = "scene") -> None:
        if not self.eps:
            raise ConfigError(f"{path}.eps: at least one eps is needed")


@dataclass(frozen=True)
class ReferenceSettings:
    """The eps -> 0 fit that serves as the reference of each scene."""

    h_over_eps: tuple[float, ...] = setting((0.5, 1.0 / 3.0, 0.25),
                                            doc="grids of each reference eps")
    terms: tuple[str, ...] = setting(("eps2", "r2", "r4", "h2", "eps3"),
                                     doc="fit terms besides e0, most important first "
                                         "(dropped from the end when points are few)")
    max_h_over_eps: float = setting(0.51, "runs coarser than this stay out of the fit",
                                    exclusive_minimum=0.0)

    def validate(self, path: str = "reference") -> None:
        for term in self.terms:
            if term not in TERMS:
                raise ConfigError(f"{path}.terms: unknown term {term!r} "
                                  f"(known: {', '.join(TERMS)})")


@dataclass(frozen=True)
class ContinuationStudy:
    """Short continuations that measure ``continuation.stability`` (points|jumps|none)."""

    scenes: tuple[str, ...] = setting(default_factory=tuple, doc="scene names")
    at: GridPoint | None = setting(None, "where (default: the scene's first variants_at)")
    points: int = setting(4, "points after the start", minimum=1)
    step: float = setting(0.05, "beta step (fixed: step_max = step)", exclusive_minimum=0.0)
    stability: tuple[str, ...] = setting(("points", "jumps", "none"),
                                         doc="continuation.stability values to compare")


@dataclass(frozen=True)
class QuickSettings:
    """What ``--quick`` keeps: a few scenes on coarse grids (minutes)."""

    scenes: tuple[str, ...] = setting(default_factory=tuple, doc="scene names (default: all)")
    h_over_eps: tuple[float, ...] = setting((0.5,), doc="grids of the main grid")
    reference_h_over_eps: tuple[float, ...] = setting((0.5, 1.0 / 3.0),
                                                      doc="grids of the (coarse) reference")
    variants: tuple[str, ...] = setting(default_factory=tuple, doc="variant names to run")
    sharp: bool = setting(False, "also measure sharp_limit at the scenes' sharp_at points")
    continuation: bool = setting(False, "also run the continuation study")


@dataclass(frozen=True)
class TradeConfig:
    """A trade study (configs/trade.yaml)."""

    name: str = setting("trade", "name of the study")
    h_over_eps: tuple[float, ...] = setting((1.0, 0.5, 1.0 / 3.0, 0.25),
                                            doc="h/eps of every scene's main grid")
    timeout: float = setting(1800.0, "seconds after which a run is stopped and recorded failed",
                             exclusive_minimum=0.0)
    resume: bool = setting(True, "reuse runs already in OUT/runs.jsonl with the same settings")
    warm_cache: bool = setting(True, "compile the numba kernels with a throw-away run first")
    repeat_timings: int = setting(3, "runs compared with each other (the options, stability) "
                                     "are repeated this often and the least time kept",
                                  minimum=1)
    scenes: tuple[SceneStudy, ...] = setting(default_factory=tuple, doc="the scenes")
    variants: tuple[Variant, ...] = setting(default_factory=tuple, doc="option variants")
    reference: ReferenceSettings = setting(default_factory=ReferenceSettings)
    continuation: ContinuationStudy = setting(default_factory=ContinuationStudy)
    quick: QuickSettings = setting(default_factory=QuickSettings)
    targets: tuple[float, ...] = setting((0.01, 0.001), doc="relative errors in e of the "
                                         "recommendations table")

    def validate(self, path: str = "") -> None:
        names = [s.name for s in self.scenes]
        if not names:
            raise ConfigError("scenes: at least one scene is needed")
        if len(set(names)) != len(names):
            raise ConfigError("scenes: scene names must be unique")
        variants = [v.name for v in self.variants]
        if len(set(variants)) != len(variants):
            raise ConfigError("variants: variant names must be unique")
        for key, wanted, known in (("quick.scenes", self.quick.scenes, names),
                                   ("continuation.scenes", self.continuation.scenes, names),
                                   ("quick.variants", self.quick.variants, variants)):
            for item in wanted:
                if item not in known:
                    raise ConfigError(f"{key}: {item!r} is not defined (known: {', '.join(known)})")
        for mode in self.continuation.stability:
            if mode not in ("points", "jumps", "none"):
                raise ConfigError(f"continuation.stability: {mode!r} is not points, jumps or none")


def load_trade(path: str | Path | None, overrides=(), data: dict | None = None) -> TradeConfig:
    """Read and validate a trade study; ``--set`` overrides address its keys (``timeout=60``)."""
    raw = read_yaml(path) if path is not None else (data or {})
    raw = apply_overrides(raw, overrides)
    config = load_into(TradeConfig, raw)
    for i, scene in enumerate(config.scenes):
        try:
            overrides, _ = _grid_overrides(scene, scene.eps[0], config.h_over_eps[0])
            load_scene(scene.config, list(scene.set) + overrides)
        except ConfigError as exc:
            raise ConfigError(f"scenes[{i}] ({scene.name}): {exc}") from exc
    return config


# ================================================================================ runs
@dataclass
class RunSpec:
    """One run of the study (one subprocess)."""

    scene: str
    kind: str  # solve | continuation
    variant: str  # "base" or a variant's name (or "stability=MODE")
    eps: float
    h_over_eps: float
    config: str
    overrides: list
    h: float
    roles: set = field(default_factory=set)  # grid, variant, reference, sharp, stability
    sharp: bool = False
    step: float = 0.05
    continuation: dict | None = None
    shape: str | None = None

    @property
    def key(self) -> str:
        return json.dumps([self.scene, self.kind, self.config, sorted(self.overrides),
                           self.sharp, self.continuation, self.step], sort_keys=True)

    @property
    def label(self) -> str:
        text = f"eps {self.eps:g}, h {self.h:.3g}"
        return text if self.variant == "base" else f"{text}, {self.variant}"

    def child_spec(self) -> dict:
        return {"kind": self.kind, "config": self.config, "overrides": self.overrides,
                "sharp": self.sharp, "step": self.step, "continuation": self.continuation}


def _grid_overrides(scene_study: SceneStudy, eps: float, ratio: float,
                    unmirror: bool = False) -> tuple[list, float]:
    """Overrides of eps and of a square grid of mesh ~ ratio * eps on the scene's domain
    (with ``unmirror``, on the whole of a mirrored domain)."""
    from .config import DomainSettings, GridSettings

    # the scene file's grid need not be square on the overridden domain: read the sections
    raw = apply_overrides(read_yaml(scene_study.config), scene_study.set)
    domain = load_into(DomainSettings, raw.get("domain"), "domain")
    grid = load_into(GridSettings, raw.get("grid"), "grid")
    r_max, z_length = domain.r_max, domain.z_length
    if unmirror and domain.mirror:
        z_length *= 2.0
    m = max(4, round(r_max / (ratio * eps)))
    h = r_max / m
    n = max(4, round(z_length / h))
    if grid.quadrature == "simpson":
        m += m % 2 if grid.variant == "node" else 0
        h = r_max / m
        n = round(z_length / h)
        n += n % 2
    extra = ["domain.mirror=false"] if unmirror else []
    return ([f"model.eps={eps!r}", f"grid.m={m}", f"grid.n={n}",
             f"domain.z_length={n * h!r}"] + extra, h)


def plan(config: TradeConfig, quick: bool = False) -> list[RunSpec]:
    """The runs of the study (deduplicated: a run serving several roles is run once)."""
    runs: dict[str, RunSpec] = {}

    def add(spec: RunSpec, role: str):
        existing = runs.get(spec.key)
        if existing is None:
            runs[spec.key] = spec
            existing = spec
        existing.roles.add(role)

    q = config.quick
    wanted = set(q.scenes) if (quick and q.scenes) else {s.name for s in config.scenes}
    variants = [v for v in config.variants if not quick or v.name in q.variants]
    for sc in config.scenes:
        if sc.name not in wanted:
            continue
        eps_list = (sc.quick_eps or sc.eps[:1]) if quick else sc.eps
        ratios = q.h_over_eps if quick else (sc.h_over_eps or config.h_over_eps)
        ref_eps = (sc.quick_eps or sc.eps[:1]) if quick else (sc.reference_eps or sc.eps)
        ref_ratios = q.reference_h_over_eps if quick else config.reference.h_over_eps

        def spec(eps, ratio, extra=(), variant="base", sharp=False, unmirror=False):
            overrides, h = _grid_overrides(sc, eps, ratio, unmirror)
            return RunSpec(sc.name, "solve", variant, eps, ratio, sc.config,
                           list(sc.set) + overrides + list(extra), h, sharp=sharp,
                           step=sc.step, shape=sc.shape)

        for eps in eps_list:
            for ratio in ratios:
                add(spec(eps, ratio), "grid")
        for eps in ref_eps:
            for ratio in ref_ratios:
                add(spec(eps, ratio), "reference")
        points = sc.variants_at
        if quick:
            points = [p for p in points if p.eps in eps_list] or \
                [GridPoint(eps_list[0], ratios[0])]
        for point in points:
            add(spec(point.eps, point.h_over_eps), "variant")
            for v in variants:
                if v.symmetric_only and not sc.symmetric:
                    continue
                add(spec(point.eps, point.h_over_eps, v.set, v.name, unmirror=v.unmirror),
                    "variant")
        if not quick or q.sharp:
            sharp_points = sc.sharp_at if not quick else \
                [p for p in sc.sharp_at if p.eps in eps_list]
            for point in sharp_points:
                add(spec(point.eps, point.h_over_eps, (), "sharp-limit", sharp=True), "sharp")
    cs = config.continuation
    if not quick or q.continuation:
        for name in cs.scenes:
            if name not in wanted:
                continue
            sc = next(s for s in config.scenes if s.name == name)
            point = cs.at or (sc.variants_at[0] if sc.variants_at else
                              GridPoint(sc.eps[0], config.h_over_eps[0]))
            overrides, h = _grid_overrides(sc, point.eps, point.h_over_eps)
            for mode in cs.stability:
                cont = {"points": cs.points, "step": cs.step, "stability": mode}
                add(RunSpec(sc.name, "continuation", f"stability={mode}", point.eps,
                            point.h_over_eps, sc.config, list(sc.set) + overrides, h,
                            step=cs.step, continuation=cont, shape=sc.shape), "stability")
    return list(runs.values())


# ================================================================================ child
def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _run_child(spec: dict) -> dict:
    """Do one run in this process (the child) and return what was measured."""
    from . import scene as scene_module
    from .classify import classify
    from .diagnostics import diagnose, reduced_energy
    from .grid import unfold
    from .linear import Factorizer
    from .solver import relax

    out: dict = {"base_rss_mb": _rss_mb()}
    scene = load_scene(spec["config"], spec["overrides"])
    if spec["kind"] == "continuation":
        return {**out, **_run_continuation(scene, spec["continuation"])}
    # solve_scene keeps only the last relaxation's counts when domain.auto refits the
    # box (and the mirror check's own); count every relaxation it makes instead.
    calls = []
    original = scene_module.relax

    def counting(*args, **kwargs):
        result = original(*args, **kwargs)
        calls.append(result)
        return result

    scene_module.relax = counting
    cpu0, t0 = _cpu(), time.perf_counter()
    try:
        solved = scene_module.solve_scene(scene)
    finally:
        scene_module.relax = original
    wall = time.perf_counter() - t0
    cpu = _cpu() - cpu0
    d, r = solved.diagnostics, solved.result
    shape = classify(*unfold(solved.grid, r.u)).name
    out.update(
        wall_seconds=wall, cpu_seconds=cpu, solve_seconds=sum(c.seconds for c in calls),
        newton_steps=sum(c.newton_steps for c in calls), relaxations=len(calls),
        converged=bool(r.converged), reason=r.reason, e=d.reduced_energy, W=d.W,
        v=d.reduced_volume, v_level_set=d.level_set_reduced_volume,
        touches_boundary=bool(d.touches_boundary), shape=shape,
        grid_m=solved.grid.m, grid_n=solved.grid.n, unknowns=solved.grid.size,
        h=solved.grid.h, eps=scene.model.eps, alpha=scene.model.alpha, beta=scene.model.beta,
        m_area=scene.model.m_area, area_error=d.area_error, volume_error=d.volume_error,
        linear_solver=r.linear_solver,
    )
    if solved.mirror_check is not None:
        mc = solved.mirror_check
        out.update(mirror_W_full=mc.W_full, mirror_agrees=bool(mc.agrees),
                   mirror_newton=mc.newton_steps)
    if not r.converged:
        out["peak_rss_mb"] = _rss_mb()
        return out
    # The next point of a continuation: the same state relaxed a step away (beta, or the
    # volume when the area is free), warm-started as `vesicle continue` does.
    factorizer = Factorizer(scene.solver.linear_solver)
    problem = solved.problem
    if problem.m_area > 0.0:
        nxt = problem.with_beta(problem.beta + spec["step"])
    else:
        nxt = dataclasses.replace(problem, alpha=problem.alpha * (1.0 + spec["step"] / 5.0))
    t1 = time.perf_counter()
    step = relax(nxt, r.u, scene.solver, newton_first=True, lam_area=r.area_multiplier,
                 factorizer=factorizer)
    diagnose(nxt, step.u)
    classify(*unfold(nxt.grid, step.u))
    out.update(step_seconds=time.perf_counter() - t1, step_newton=step.newton_steps,
               step_converged=bool(step.converged),
               step_e=reduced_energy(nxt.parts(step.u).bending, nxt.kappa))
    if spec.get("sharp"):
        t2, c2 = time.perf_counter(), _cpu()
        est = sharp_limit(scene, problem, r.u, r.area_multiplier, factorizer, details=True)
        out.update(sharp_e=est.e0, sharp_seconds=time.perf_counter() - t2,
                   sharp_cpu_seconds=_cpu() - c2, sharp_newton=est.newton_steps,
                   sharp_reason=est.reason, sharp_points=est.points)
    out["peak_rss_mb"] = _rss_mb()
    return out


def _run_continuation(scene, cont: dict) -> dict:
    from .continuation import run_new
    from .config import LegSettings
    from .storage import read_branch

    beta = scene.model.beta
    settings = dataclasses.replace(
        scene.continuation, legs=(LegSettings(to=beta + cont["points"] * cont["step"]),),
        step=cont["step"], step_max=cont["step"], stability=cont["stability"],
        max_points=cont["points"] + 1)
    scene = dataclasses.replace(scene, continuation=settings)
    stamps = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "branch.h5"
        cpu0, t0 = _cpu(), time.perf_counter()
        run_new(scene, path, callback=lambda point, record: stamps.append(
            time.perf_counter()))
        wall = time.perf_counter() - t0
        cpu = _cpu() - cpu0
        branch = read_branch(path)
        pts = branch.points
        seconds = np.asarray(pts["seconds"], float)
        newton = np.asarray(pts["newton_steps"], float)
        # from one recorded point to the next: solve, diagnostics, classification, the
        # stability analysis when asked for, and writing the point
        gaps = np.diff(stamps)
        return {
            "wall_seconds": wall, "cpu_seconds": cpu, "points": int(len(seconds)),
            "start_seconds": stamps[0] - t0 if stamps else math.nan,
            "seconds_per_point": float(gaps.mean()) if gaps.size else math.nan,
            "solve_seconds_per_point": float(seconds[1:].mean()) if len(seconds) > 1 else math.nan,
            "newton_steps": int(newton.sum()), "converged": bool(np.all(pts["converged"])),
            "W": float(pts["W"][-1]), "e": float(pts["reduced_energy"][-1]),
            "W_all": [float(x) for x in pts["W"]],
            "beta_last": float(pts["beta"][-1]), "peak_rss_mb": _rss_mb(),
            "shape": pts["shape"][-1].decode() if isinstance(pts["shape"][-1], bytes)
            else str(pts["shape"][-1]),
        }


def _child_main() -> None:
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    spec = json.loads(sys.stdin.read())
    try:
        out = _run_child(spec)
        out["ok"] = True
    except Exception as exc:  # reported to the parent, which records the failure
        out = {"ok": False, "error": f"{type(exc).__name__}: {exc}", "peak_rss_mb": _rss_mb()}
    sys.stdout.write(CHILD_MARKER + json.dumps(out, default=_json_default) + "\n")
    sys.stdout.flush()


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def run_child_process(spec: dict, timeout: float) -> dict:
    """Run ``spec`` in a fresh interpreter; the parent adds its own wall time and load."""
    load = os.getloadavg()[0]
    start = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-m", "vesicle_cli.trade", "--child"],
                              input=json.dumps(spec), capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"ok": False, "error": f"timeout after {timeout:g} s", "load_1min": load,
                "process_seconds": time.perf_counter() - start}
    elapsed = time.perf_counter() - start
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(CHILD_MARKER)]
    if not lines:
        tail = proc.stderr.strip().splitlines()[-3:]
        return {"ok": False, "error": f"child exited {proc.returncode}: {' | '.join(tail)}",
                "load_1min": load, "process_seconds": elapsed}
    out = json.loads(lines[-1][len(CHILD_MARKER):])
    out.update(process_seconds=elapsed, load_1min=load,
               load_1min_after=os.getloadavg()[0])
    warnings = [ln for ln in proc.stderr.splitlines() if "WARNING" in ln]
    if warnings:
        out["warnings"] = " | ".join(w[:160] for w in warnings[:3])
    return out


def warm_cache(timeout: float = 600.0) -> dict:
    """Compile every numba kernel into the on-disk cache with a throw-away run, so that
    no timed run pays for compilation."""
    data = {"name": "warm", "domain": {"r_max": 1.2, "z_length": 1.2, "mirror": True},
            "grid": {"m": 24, "n": 24}, "model": {"eps": 0.1, "beta": 5.3},
            "seed": {"shape": "spheroid"}}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "warm.yaml"
        path.write_text(json.dumps(data))
        spec = {"kind": "solve", "config": str(path), "overrides": [], "sharp": True,
                "step": 0.05, "continuation": None}
        return run_child_process(spec, timeout)


# ========================================================================= the study
CSV_COLUMNS = [
    "scene", "kind", "variant", "label", "eps", "h", "h_over_eps", "tolerance", "options",
    "grid", "unknowns", "wall_seconds", "solve_seconds", "cpu_seconds", "process_seconds",
    "newton_steps", "peak_rss_mb", "base_rss_mb", "e", "v", "v_level_set", "W", "converged",
    "reason", "shape", "shape_ok", "touches_boundary", "step_seconds", "step_newton",
    "e_ref", "e_error", "e_rel_error", "v_ref", "v_error", "v_level_set_error",
    "sharp_e", "sharp_seconds", "sharp_newton", "sharp_rel_error",
    "mirror_W_full", "mirror_agrees", "points", "seconds_per_point", "samples", "load_1min",
    "roles",
    "error",
]
"""Columns of OUT/trade.csv (docs/trade.md explains each)."""


@dataclass
class SceneReference:
    scene: str
    e_ref: float
    e_uncertainty: float
    v_ref: float
    source: str  # "exact" or "fit"
    fit: Fit | None = None
    fit_v: Fit | None = None
    exact_e: float | None = None

    def as_dict(self) -> dict:
        return {"scene": self.scene, "e_ref": self.e_ref, "e_uncertainty": self.e_uncertainty,
                "v_ref": self.v_ref, "source": self.source, "exact_e": self.exact_e,
                "fit_e": None if self.fit is None else self.fit.as_dict(),
                "fit_v_level_set": None if self.fit_v is None else self.fit_v.as_dict()}


@dataclass
class TradeReport:
    out_dir: Path
    rows: list
    references: dict
    recommendations: list
    options: list
    plots: list
    quick: bool
    failed: int = 0

    def summary(self) -> str:
        lines = [f"trade study: {len(self.rows)} runs ({self.failed} failed) -> "
                 f"{self.out_dir / 'trade.csv'}" + (" [quick]" if self.quick else "")]
        present = {r["scene"] for r in self.rows}
        lines.append("references (sharp limit):")
        for ref in self.references.values():
            if ref.scene not in present:
                continue
            text = f"  {ref.scene}: e_ref = {ref.e_ref:.6g}"
            if np.isfinite(ref.e_uncertainty):
                text += f" +- {ref.e_uncertainty:.2g}"
            text += f" ({ref.source}), v_ref = {ref.v_ref:.6g}"
            if ref.fit is not None and ref.source == "exact":
                text += f"; fit gives {ref.fit.e0:.6g} +- {ref.fit.uncertainty:.2g}"
            elif ref.exact_e is not None:
                text += f"; known value {ref.exact_e:.6g}"
            if ref.fit_v is not None:
                text += f"; level-set v fit {ref.fit_v.e0:.6g}"
            lines.append(text)
        sharp = [r for r in self.rows if r["variant"] == "sharp-limit"]
        if sharp:
            lines.append("sharp_limit per point:")
        for r in sharp:
            if isinstance(r.get("sharp_e"), float) and np.isfinite(r["sharp_e"]):
                lines.append(f"  {r['scene']} eps {r['eps']:g}, h {r['h']:.3g}: e {r['e']:.6g} "
                             f"-> {r['sharp_e']:.6g} (error {_pct(r.get('e_rel_error'))} -> "
                             f"{_pct(r.get('sharp_rel_error'))}), {r['sharp_seconds']:.1f} s, "
                             f"{r['sharp_newton']} Newton")
            else:
                lines.append(f"  {r['scene']} eps {r['eps']:g}, h {r['h']:.3g}: no estimate "
                             f"({r['error']})")
        lines.append("recommendations:")
        for rec in self.recommendations:
            lines.append("  " + rec["text"])
        lines.append("options (variant against the base run at the same point):")
        for opt in self.options:
            lines.append("  " + opt["text"])
        for plot in self.plots:
            lines.append(f"  plot: {plot}")
        return "\n".join(lines)


def _pct(x) -> str:
    return f"{100 * x:.2g}%" if isinstance(x, float) and np.isfinite(x) else "?"


def _load_done(path: Path) -> dict:
    """key -> the samples (results) of that run in the journal: successful ones, or the one
    that ran out of time (a crashed run is tried again; a slow one would only time out)."""
    done: dict = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            result = record.get("result", {})
            if result.get("ok") or str(result.get("error", "")).startswith("timeout"):
                done.setdefault(record["key"], []).append(result)
    return done


TIMING_FIELDS = ("wall_seconds", "cpu_seconds", "solve_seconds", "process_seconds",
                 "step_seconds", "sharp_seconds", "sharp_cpu_seconds", "seconds_per_point",
                 "start_seconds", "solve_seconds_per_point")


def merge_samples(samples: list) -> dict:
    """One result from repeated runs: the first run's values, each time the least of all
    runs (on a shared machine the least is the best estimate of the cost itself)."""
    ok = [s for s in samples if s.get("ok")]
    if not ok:
        return samples[-1]
    out = dict(ok[0])
    for key in TIMING_FIELDS:
        values = [s[key] for s in ok if isinstance(s.get(key), (int, float))
                  and math.isfinite(s[key])]
        if values:
            out[key] = min(values)
    out["samples"] = len(ok)
    out["wall_seconds_samples"] = [s.get("wall_seconds") for s in ok]
    energies = {round(s["e"], 9) for s in ok if isinstance(s.get("e"), float)}
    if len(energies) > 1:
        log.warning("repeated runs disagree in e: %s", sorted(energies))
    return out


def _wanted_samples(config: "TradeConfig", spec: RunSpec) -> int:
    return config.repeat_timings if spec.roles & {"variant", "stability"} else 1


def run_trade(config_path, overrides=(), out_dir=Path("runs/trade"), quick: bool = False,
              quiet: bool = False) -> TradeReport:
    """Run (or resume) the study of ``config_path`` and write OUT/trade.csv, the plots and
    OUT/reference.json; returns the report."""
    config = load_trade(config_path, overrides)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    specs = plan(config, quick)
    journal = out_dir / ("runs-quick.jsonl" if quick else "runs.jsonl")
    done = _load_done(journal) if config.resume else {}

    def missing(spec):
        have = done.get(spec.key, [])
        if any(str(h.get("error", "")).startswith("timeout") for h in have):
            return 0
        return max(0, _wanted_samples(config, spec) - len(have))

    todo = [s for s in specs for _ in range(missing(s))]
    log.info("trade: %d runs planned, %d runs to do (%d samples in %s)", len(specs), len(todo),
             sum(len(v) for v in done.values()), journal)
    if todo and config.warm_cache:
        warm = warm_cache(config.timeout)
        if not warm.get("ok"):
            raise VesicleError(f"the warm-up run failed: {warm.get('error')}")
    with journal.open("a") as f:
        for i, spec in enumerate(todo, 1):
            result = run_child_process(spec.child_spec(), config.timeout)
            record = {"key": spec.key, "result": result}
            f.write(json.dumps(record, default=_json_default) + "\n")
            f.flush()
            if result.get("ok") or str(result.get("error", "")).startswith("timeout"):
                done.setdefault(spec.key, []).append(result)
            msg = (f"[{i}/{len(todo)}] {spec.scene} {spec.kind} {spec.label}: "
                   + (f"{result.get('wall_seconds', math.nan):.1f} s, "
                      f"e = {result.get('e', math.nan):.6g}" if result.get("ok")
                      else f"FAILED ({result.get('error')})")
                   + f" (load {result.get('load_1min', math.nan):.1f})")
            (log.warning if not result.get("ok") else log.info)(msg)
    rows = [_row(spec, merge_samples(done[spec.key]) if done.get(spec.key) else
                 {"ok": False, "error": "no successful run"}) for spec in specs]
    return finish(config, specs, rows, out_dir, quick)


def _row(spec: RunSpec, result: dict) -> dict:
    opts = [o for o in spec.overrides if not o.startswith(("model.eps=", "grid.m=", "grid.n=",
                                                           "domain.z_length="))]
    tol = next((float(o.split("=", 1)[1]) for o in reversed(spec.overrides)
                if o.startswith("solver.tolerance=")), math.nan)
    if not np.isfinite(tol):
        tol = load_scene(spec.config, spec.overrides).solver.tolerance
    row = {c: "" for c in CSV_COLUMNS}
    row.update(scene=spec.scene, kind=spec.kind, variant=spec.variant, label=spec.label,
               eps=spec.eps, h=spec.h, h_over_eps=round(spec.h / spec.eps, 4), tolerance=tol,
               options=";".join(opts), roles=";".join(sorted(spec.roles)))
    ok = bool(result.get("ok"))
    for key in CSV_COLUMNS:
        if key in result and key not in ("eps", "h"):
            row[key] = result[key]
    if "grid_m" in result:
        row["grid"] = f"{result['grid_m']}x{result['grid_n']}"
    if spec.kind == "solve" and ok:
        row["shape_ok"] = spec.shape is None or result.get("shape") == spec.shape
    row["converged"] = bool(result.get("converged", False)) if ok else False
    row["error"] = result.get("error", "") or result.get("sharp_reason", "")
    row["_result"] = result
    row["_spec"] = spec
    return row


def _good(row) -> bool:
    return row["kind"] == "solve" and row["converged"] is True and row["shape_ok"] is not False \
        and isinstance(row["e"], float)


def references(config: TradeConfig, specs, rows, quick: bool) -> dict:
    """The sharp-limit reference of each scene (exact where known, else the fit)."""
    out = {}
    ref_cfg = config.reference
    for sc in config.scenes:
        mine = [r for r in rows if r["scene"] == sc.name and "reference" in r["_spec"].roles
                and _good(r) and r["h_over_eps"] <= ref_cfg.max_h_over_eps]
        overrides, _ = _grid_overrides(sc, sc.eps[0], config.h_over_eps[0])
        scene = load_scene(sc.config, list(sc.set) + overrides)
        v0 = 6.0 * math.sqrt(math.pi) * scene.model.alpha / scene.model.beta ** 1.5
        v_ref = sc.exact_v if sc.exact_v is not None else v0
        fit = fit_v = None
        if mine:
            eps = np.array([r["eps"] for r in mine])
            h = np.array([r["h"] for r in mine])
            try:
                fit = extrapolate(eps, h, np.array([r["e"] for r in mine]), ref_cfg.terms,
                                  min_dof=1)
                fit_v = extrapolate(eps, h, np.array([r["v_level_set"] for r in mine]),
                                    ref_cfg.terms, min_dof=1)
            except ValueError as exc:
                log.warning("%s: no reference fit (%s)", sc.name, exc)
        if sc.exact_e is not None:
            out[sc.name] = SceneReference(sc.name, sc.exact_e, 0.0, v_ref, "exact", fit, fit_v,
                                          sc.exact_e)
        elif fit is not None:
            out[sc.name] = SceneReference(sc.name, fit.e0, fit.uncertainty, v_ref, "fit", fit,
                                          fit_v, sc.check_e)
        else:
            out[sc.name] = SceneReference(sc.name, math.nan, math.nan, v_ref, "none")
    return out


def finish(config: TradeConfig, specs, rows, out_dir: Path, quick: bool) -> TradeReport:
    """Errors against the references, the CSV, the plots and the report."""
    refs = references(config, specs, rows, quick)
    for row in rows:
        ref = refs.get(row["scene"])
        if ref is None or row["kind"] != "solve":
            continue
        row["e_ref"] = ref.e_ref
        row["v_ref"] = ref.v_ref
        if isinstance(row["e"], float):
            row["e_error"] = row["e"] - ref.e_ref
            row["e_rel_error"] = abs(row["e"] - ref.e_ref) / abs(ref.e_ref)
            row["v_error"] = row["v"] - ref.v_ref
            row["v_level_set_error"] = row["v_level_set"] - ref.v_ref
        if isinstance(row.get("sharp_e"), float) and np.isfinite(row["sharp_e"]):
            row["sharp_rel_error"] = abs(row["sharp_e"] - ref.e_ref) / abs(ref.e_ref)
    with (out_dir / "trade.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(row[k]) for k in CSV_COLUMNS})
    (out_dir / "reference.json").write_text(json.dumps(
        {k: v.as_dict() for k, v in refs.items()}, indent=2, default=_json_default))
    plots = []
    for sc in config.scenes:
        mine = [r for r in rows if r["scene"] == sc.name and r["kind"] == "solve"]
        if mine:
            plots.append(pareto_plot(mine, out_dir / f"pareto-{sc.name}.png", sc.name,
                                     refs.get(sc.name)))
    for sc in config.scenes:
        ref = refs.get(sc.name)
        if ref is not None and ref.fit is not None:
            mine = [r for r in rows if r["scene"] == sc.name and r["kind"] == "solve"]
            plots.append(fit_plot(mine, ref, out_dir / f"fit-{sc.name}.png",
                                  config.reference.max_h_over_eps))
    recs = recommendations(config, rows)
    opts = option_effects(config, rows)
    (out_dir / "summary.json").write_text(json.dumps(
        {"recommendations": recs, "options": opts}, indent=2, default=_json_default))
    failed = sum(1 for r in rows if r["error"] and not r["converged"])
    return TradeReport(out_dir, rows, refs, recs, opts, plots, quick, failed)


def _fmt(value):
    if isinstance(value, float):
        return "" if not np.isfinite(value) else f"{value:.10g}"
    if isinstance(value, (list, dict)):
        return json.dumps(value, default=_json_default)
    return value


# ============================================================================== plots
_STYLE = {"font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 7,
          "xtick.labelsize": 7, "ytick.labelsize": 7, "savefig.dpi": 150,
          "savefig.bbox": "tight"}


def pareto_front(times, errors) -> list[int]:
    """Indices of the points no other point beats in both time and error, by time."""
    order = sorted(range(len(times)), key=lambda i: (times[i], errors[i]))
    front, best = [], math.inf
    for i in order:
        if errors[i] < best:
            front.append(i)
            best = errors[i]
    return front


def pareto_plot(rows, path: Path, title: str, ref: SceneReference | None = None) -> Path:
    """Relative error in e against time, log-log: from the seed and per continuation point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("wall_seconds", "time of a solve from the seed [s]"),
              ("step_seconds", "time of the next continuation point [s]")]
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.6))
        for ax, (column, xlabel) in zip(axes, panels):
            every = [r for r in rows if _good(r) and isinstance(r.get(column), float)
                     and isinstance(r.get("e_rel_error"), float) and r["e_rel_error"] > 0]
            pts = [r for r in every if r["variant"] != "sharp-limit"]
            if not pts:
                ax.set_axis_off()
                continue
            variants = sorted({r["variant"] for r in pts}, key=lambda v: (v != "base", v))
            colours = dict(zip(variants, plt.cm.tab10(np.linspace(0, 1, max(10, len(variants))))))
            for r in pts:
                ax.scatter(r[column], r["e_rel_error"], s=14, color=colours[r["variant"]],
                           zorder=3)
                ax.annotate(f"{r['eps']:g}/{r['h']:.3g}" + ("" if r["variant"] == "base"
                                                           else f" {r['variant']}"),
                            (r[column], r["e_rel_error"]), fontsize=5, xytext=(2, 2),
                            textcoords="offset points", alpha=0.8)
            times = [r[column] for r in pts]
            errs = [r["e_rel_error"] for r in pts]
            front = pareto_front(times, errs)
            fx = [times[i] for i in front]
            fy = [errs[i] for i in front]
            ax.step(fx, fy, where="post", color="k", lw=0.8, zorder=2, label="Pareto front")
            sharp = [r for r in every if isinstance(r.get("sharp_rel_error"), float)]
            if sharp:
                ax.scatter([r[column] + r["sharp_seconds"] for r in sharp],
                           [max(r["sharp_rel_error"], 1e-7) for r in sharp], marker="*", s=50,
                           color="crimson", zorder=4, label="with sharp_limit")
            for v in variants:
                ax.scatter([], [], color=colours[v], s=14, label=v)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("|e - e_ref| / e_ref")
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
            ax.legend(loc="best", fontsize=6)
        label = title
        if ref is not None and np.isfinite(ref.e_ref):
            label += f"  (e_ref = {ref.e_ref:.5g}, {ref.source}); labels: eps/h"
        fig.suptitle(label)
        fig.savefig(path)
        plt.close(fig)
    return path


def fit_plot(rows, ref: SceneReference, path: Path, max_ratio: float) -> Path:
    """The reference fit of a scene: e against (h/eps)^2 at each eps, the fitted model,
    and e0 with its uncertainty (and the known value, where there is one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fit = ref.fit
    pts = [r for r in rows if _good(r) and r["variant"] == "base" and "reference" in r["roles"]
           and r["h_over_eps"] <= max_ratio]
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(5.0, 3.8))
        eps_values = sorted({r["eps"] for r in pts}, reverse=True)
        colours = plt.cm.viridis(np.linspace(0.0, 0.85, max(1, len(eps_values))))
        for eps, colour in zip(eps_values, colours):
            mine = sorted((r for r in pts if r["eps"] == eps), key=lambda r: r["h"])
            x = np.array([(r["h"] / eps) ** 2 for r in mine])
            ax.plot(x, [r["e"] for r in mine], "o", color=colour, ms=4, label=f"eps = {eps:g}")
            xs = np.linspace(0.0, max(0.26, x.max() * 1.05), 50)
            ax.plot(xs, fit.predict(eps, np.sqrt(xs) * eps), "-", color=colour, lw=0.8)
        ax.errorbar([0.0], [fit.e0], yerr=[fit.uncertainty if np.isfinite(fit.uncertainty)
                                            else 0.0], fmt="s", color="k", ms=4,
                    label=f"e0 = {fit.e0:.6g} +- {fit.uncertainty:.1g}")
        if ref.exact_e is not None:
            ax.axhline(ref.exact_e, color="crimson", lw=0.8, ls="--",
                       label=f"known {ref.exact_e:.6g}")
        ax.set_xlabel("(h / eps)^2")
        ax.set_ylabel("reduced energy e")
        ax.set_title(f"{ref.scene}: e = e0 + " + " + ".join(fit.terms))
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=6, loc="best")
        fig.savefig(path)
        plt.close(fig)
    return path


# ==================================================================== recommendations
def _settings(rows) -> dict:
    """(method, eps, h/eps) -> {scene: {err, step, wall, h}}; err = inf where the run failed
    or lost its class. ``method`` is "raw" (the base options) or "sharp" (with sharp_limit:
    its extra solves are added to the times)."""
    groups: dict = {}
    for r in rows:
        if r["kind"] != "solve" or r["variant"] not in ("base", "sharp-limit"):
            continue
        sharp = r["variant"] == "sharp-limit"
        key = ("sharp" if sharp else "raw", r["eps"], r["h_over_eps"])
        entry = {"err": math.inf, "step": math.inf, "wall": math.inf, "h": r["h"]}
        if _good(r):
            err = r.get("sharp_rel_error") if sharp else r.get("e_rel_error")
            extra = r.get("sharp_seconds") if sharp else 0.0
            if isinstance(err, float) and isinstance(extra, float) and \
                    isinstance(r.get("step_seconds"), float):
                entry = {"err": err, "step": r["step_seconds"] + extra,
                         "wall": r["wall_seconds"] + extra, "h": r["h"]}
        groups.setdefault(key, {})[r["scene"]] = entry
    return groups


def _describe(key, group) -> dict:
    method, eps, ratio = key
    return {"method": method, "eps": eps, "h_over_eps": ratio,
            "h": {sc: round(g["h"], 5) for sc, g in group.items()},
            "worst_rel_error": max(g["err"] for g in group.values()),
            "mean_step_seconds": float(np.mean([g["step"] for g in group.values()])),
            "mean_seconds_from_seed": float(np.mean([g["wall"] for g in group.values()])),
            "scenes": sorted(group)}


def _setting_text(d: dict) -> str:
    text = f"eps = {d['eps']:g}, h = {d['h_over_eps']:.3g} eps"
    if d["method"] == "sharp":
        text += " + continuation.sharp_limit"
    return text


def recommendations(config: TradeConfig, rows) -> list[dict]:
    """For each target error: the cheapest setting (eps, h/eps, with or without the sharp
    limit) that meets it on every scene, and on each scene alone; plus the cheapest setting
    at which every scene keeps its class (the branch survey). Cheapest = least mean time of
    a continuation point (the warm-started next point, plus sharp_limit's solves)."""
    groups = _settings(rows)
    scenes = sorted({sc for g in groups.values() for sc in g})
    out = []
    complete = {k: g for k, g in groups.items() if set(g) == set(scenes)}
    survey = [_describe(k, g) for k, g in complete.items()
              if k[0] == "raw" and all(np.isfinite(x["err"]) for x in g.values())]
    if survey:
        d = min(survey, key=lambda x: x["mean_step_seconds"])
        d.update(target="survey", text=(
            f"coarse branch survey (every scene keeps its class): {_setting_text(d)}, about "
            f"{d['mean_step_seconds']:.2g} s per point (worst error in e "
            f"{100 * d['worst_rel_error']:.2g}%)"))
        out.append(d)
    for target in config.targets:
        for method in ("raw", "sharp"):
            meets = [_describe(k, g) for k, g in complete.items() if k[0] == method]
            meets = [d for d in meets if d["worst_rel_error"] <= target]
            label = "" if method == "raw" else " (with the sharp limit)"
            if not meets:
                out.append({"target": target, "method": method,
                            "text": f"{100 * target:g}% in e{label}: no setting of the study "
                                    "meets it on every scene"})
                continue
            d = min(meets, key=lambda x: x["mean_step_seconds"])
            d.update(target=target, text=(
                f"{100 * target:g}% in e{label}: {_setting_text(d)}, about "
                f"{d['mean_step_seconds']:.2g} s per point ({d['mean_seconds_from_seed']:.2g} s "
                f"from a seed; worst {100 * d['worst_rel_error']:.2g}%)"))
            out.append(d)
    for sc in scenes:
        own = {k: {sc: g[sc]} for k, g in groups.items() if sc in g}
        for target in ("survey",) + tuple(config.targets):
            for method in ("raw", "sharp"):
                if target == "survey" and method == "sharp":
                    continue
                cands = [_describe(k, g) for k, g in own.items() if k[0] == method]
                ok = [d for d in cands if np.isfinite(d["worst_rel_error"])
                      and (target == "survey" or d["worst_rel_error"] <= target)]
                if not ok:
                    continue
                d = min(ok, key=lambda x: x["mean_step_seconds"])
                what = "survey" if target == "survey" else f"{100 * target:g}%"
                d.update(target=target, scene=sc, text=(
                    f"  {sc}, {what}: {_setting_text(d)} (h = {d['h'][sc]:.3g}), "
                    f"{100 * d['worst_rel_error']:.2g}%, {d['mean_step_seconds']:.2g} s per "
                    f"point, {d['mean_seconds_from_seed']:.2g} s from a seed"))
                out.append(d)
    return out


def option_effects(config: TradeConfig, rows) -> list[dict]:
    """Each variant against the base run at the same scene and point: speed-up, effect on e, W."""
    base = {(r["scene"], r["eps"], r["h_over_eps"]): r for r in rows
            if r["kind"] == "solve" and r["variant"] == "base"}
    out = []
    for r in rows:
        if r["kind"] != "solve" or r["variant"] in ("base", "sharp-limit"):
            continue
        b = base.get((r["scene"], r["eps"], r["h_over_eps"]))
        if b is None or not isinstance(b.get("wall_seconds"), float):
            continue
        entry = {"scene": r["scene"], "variant": r["variant"], "eps": r["eps"], "h": r["h"],
                 "converged": r["converged"]}
        if isinstance(r.get("wall_seconds"), float):
            entry.update(
                time_ratio=r["wall_seconds"] / b["wall_seconds"],
                cpu_ratio=r["cpu_seconds"] / b["cpu_seconds"],
                newton_base=b["newton_steps"], newton=r["newton_steps"],
                memory_ratio=(r["peak_rss_mb"] - r["base_rss_mb"])
                / max(1e-9, b["peak_rss_mb"] - b["base_rss_mb"]),
                de=r["e"] - b["e"], dW=r["W"] - b["W"], W=r["W"],
                step_ratio=(r["step_seconds"] / b["step_seconds"]
                              if isinstance(r.get("step_seconds"), float)
                              and isinstance(b.get("step_seconds"), float) else math.nan))
            entry["text"] = (f"{r['scene']} {r['variant']} (eps {r['eps']:g}, h {r['h']:.3g}): "
                             f"time x{entry['time_ratio']:.2f} of the base (CPU "
                             f"x{entry['cpu_ratio']:.2f}), "
                             f"Newton {b['newton_steps']} -> {r['newton_steps']}, "
                             f"de = {entry['de']:+.2e}, dW = {entry['dW']:+.2e}")
        else:
            entry["text"] = f"{r['scene']} {r['variant']}: failed ({r['error']})"
        out.append(entry)
    cont = [r for r in rows if r["kind"] == "continuation"]
    for sc in sorted({r["scene"] for r in cont}):
        mine = {r["variant"]: r for r in cont if r["scene"] == sc}
        ref = mine.get("stability=none")
        for name, r in mine.items():
            if not isinstance(r.get("seconds_per_point"), float):
                out.append({"scene": sc, "variant": name, "text": f"{sc} {name}: failed "
                            f"({r['error']})"})
                continue
            entry = {"scene": sc, "variant": name, "seconds_per_point": r["seconds_per_point"],
                     "W": r["W"]}
            text = f"{sc} continuation {name}: {r['seconds_per_point']:.2f} s per point"
            if ref is not None and isinstance(ref.get("seconds_per_point"), float):
                entry["slowdown"] = r["seconds_per_point"] / ref["seconds_per_point"]
                entry["dW"] = r["W"] - ref["W"]
                text += f" (x{entry['slowdown']:.2f} of none; dW = {entry['dW']:+.1e})"
            entry["text"] = text
            out.append(entry)
    return out


if __name__ == "__main__":
    if "--child" in sys.argv[1:]:
        _child_main()
    else:
        sys.exit("usage: vesicle trade --config configs/trade.yaml (this module's main is the "
                 "study's child process)")
