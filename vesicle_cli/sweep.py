"""Sweeps: many independent continuations, one Dask task each (``vesicle sweep``).

A sweep file names scenes (scene files and/or overrides) and optionally a product of
parameter lists; ``plan_sweep`` resolves it into fully validated ``Scene``s with unique,
file-system-safe names before anything runs. ``run_sweep`` runs each scene's
continuation as one task on a Dask cluster (an embedded ``LocalCluster`` on loopback,
or an existing scheduler) and writes, under the output folder,

    NAME.h5      the scene's branch file (exactly what ``vesicle continue`` writes)
    NAME.log     the task's log (appended to on resume)
    sweep.json   the manifest: every task's status, seconds, reason

A rerun skips scenes whose file is finished and resumes unfinished ones, so a sweep
that was stopped, killed or partly failed is continued by running it again. The design
and the measurements are in docs/sweep.md.
"""

from __future__ import annotations

import itertools
import json
import logging
import os
import re
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import Scene, apply_overrides, read_yaml, scene_from_json, set_dotted
from .errors import ConfigError, StorageError, VesicleError
from .settings import load_into, setting

log = logging.getLogger(__name__)

MANIFEST = "sweep.json"
THREAD_LIMITS = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
"""Set in every local worker: N single-threaded workers on N cores, not N x N threads."""

PRELOAD = "vesicle_cli.continuation"
"""What a local worker imports as it starts (everything a task needs)."""

_SAFE = re.compile(r"[^A-Za-z0-9._+-]+")


# ----------------------------------------------------------------------- the sweep file
def _flatten(mapping: dict, prefix: str = "") -> dict:
    """``{grid: {m: 1}, model.eps: 2}`` -> ``{"grid.m": 1, "model.eps": 2}``.

    Scene settings are never mappings themselves (only sections are), so a nested
    mapping always means "keys under this section".
    """
    out = {}
    for key, value in mapping.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def _check_overrides(value, path: str) -> None:
    if value is None:
        return
    if not isinstance(value, dict):
        raise ConfigError(f"{path}: expected a mapping of dotted scene keys to values, "
                          f"got {value!r}")
    for key in _flatten(value):
        if not all(key.split(".")):
            raise ConfigError(f"{path}.{key}: empty key")


@dataclass(frozen=True)
class SweepEntry:
    """One named scene of a sweep."""

    name: str | None = setting(None, "task name (default: the scene's own name); the product's "
                                     "values are appended")
    config: str | None = setting(None, "scene file, relative to the sweep file (default: base)")
    set: Any = setting(None, "overrides for this scene: {dotted.key: value}")

    def validate(self, path: str = "") -> None:
        _check_overrides(self.set, f"{path}.set")


@dataclass(frozen=True)
class SweepSettings:
    """A whole sweep file."""

    name: str | None = setting(None, "sweep name; the default output folder is runs/NAME "
                                     "(default: the file's stem)")
    base: str | None = setting(None, "scene file every entry starts from, relative to this file")
    set: Any = setting(None, "overrides for every scene: {dotted.key: value}")
    scenes: tuple[SweepEntry, ...] = setting(
        default_factory=tuple, doc="the scenes (default: one, the base scene)")
    product: Any = setting(None, "parameter lists {dotted.key: [values]}; every scene is run "
                                 "for every combination (a mapping value sets several keys "
                                 "together, e.g. grid: [{m: 100, n: 100}, {m: 200, n: 200}])")

    def validate(self, path: str = "") -> None:
        prefix = f"{path}." if path else ""
        _check_overrides(self.set, f"{prefix}set")
        if self.product is None:
            return
        if not isinstance(self.product, dict):
            raise ConfigError(f"{prefix}product: expected a mapping of dotted keys to lists, "
                              f"got {self.product!r}")
        for key, values in self.product.items():
            if not isinstance(values, list) or not values:
                raise ConfigError(f"{prefix}product.{key}: expected a non-empty list of values, "
                                  f"got {values!r}")
            for i, value in enumerate(values):
                if isinstance(value, dict):
                    _check_overrides(value, f"{prefix}product.{key}[{i}]")


@dataclass(frozen=True)
class Task:
    """One resolved continuation: its unique name is its file's name and its scene's."""

    name: str
    scene: Scene
    entry: int
    values: dict = field(default_factory=dict)

    def cost(self) -> float:
        """A rough relative cost (grid cells x path length / step) for ordering tasks."""
        s = self.scene
        path, start = 0.0, s.model.beta
        for leg in s.continuation.legs:
            path += abs(leg.to - start)
            start = leg.to
        return float(s.grid.m * s.grid.n) * max(path, 1e-3) / s.continuation.step


@dataclass(frozen=True)
class Plan:
    name: str
    path: Path
    tasks: tuple[Task, ...]


def _set_dotted(data: dict, key: str, value, where: str) -> None:
    set_dotted(data, key.split("."), json.loads(json.dumps(value)), where)


def _label(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(value, separators=(",", ":"), sort_keys=True)


def safe_name(text: str) -> str:
    """A file-system-safe name: runs of other characters become '-'."""
    return _SAFE.sub("-", text).strip("-.") or "scene"


def _short_keys(keys: list[str]) -> dict[str, str]:
    """The last component of each key, or the whole key where last components collide."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: (s if last.count(s) == 1 else k.replace(".", "_")) for k, s in zip(keys, last)}


def _suffix(combo: dict, short: dict[str, str]) -> str:
    parts = []
    for key, value in combo.items():
        items = _flatten(value) if isinstance(value, dict) else {"": value}
        for sub, item in items.items():
            text = safe_name(_label(item))
            name = short[key] if not sub else sub.rsplit(".", 1)[-1]
            # numbers read well glued to their key (eps0.03, m100); words need a dash
            glue = "" if re.match(r"^[0-9.+]", text) else "-"
            parts.append(f"{name}{glue}{text}")
    return safe_name("-".join(parts))


def plan_sweep(path: str | Path, overrides=()) -> Plan:
    """Read and validate a sweep file into its tasks; any problem raises ``ConfigError``.

    Each scene's settings are, later winning: its scene file (the entry's ``config`` or
    ``base``), the sweep's ``set``, the entry's ``set``, the product's values, and
    ``overrides`` (``key=value``, the CLI's ``--set``) applied to every scene. An entry's
    ``set`` and ``overrides`` may not touch a key that the product varies.
    """
    path = Path(path)
    raw = read_yaml(path)
    scene_sections = {"domain", "grid", "model", "seed", "solver", "continuation"}
    if scene_sections & raw.keys() and not {"scenes", "base", "product"} & raw.keys():
        raise ConfigError(f"{path}: is a scene file, not a sweep file (it has "
                          f"{', '.join(sorted(scene_sections & raw.keys()))}); run it with "
                          "'vesicle continue', or list it under 'scenes:' or as 'base:' of a "
                          "sweep file (docs/sweep.md)")
    sweep = load_into(SweepSettings, raw)
    here = path.parent
    cli = apply_overrides({}, list(overrides))
    cli_keys = set(_flatten(cli))
    product = dict(sweep.product or {})
    product_keys = {}
    for key, values in product.items():
        for value in values:
            for sub in (_flatten(value) if isinstance(value, dict) else {"": None}):
                product_keys[f"{key}.{sub}" if sub else key] = key
    common = _flatten(sweep.set or {})
    # The sweep's own set is a baseline like the base file, which the product varies; a
    # scene's set or --set on a varied key would leave names that lie about the values.
    for key in cli_keys:
        if key in product_keys:
            raise ConfigError(f"--set {key}: the key is varied by product.{product_keys[key]}; "
                              "change the product instead")
    combos = [dict(zip(product, values)) for values in itertools.product(*product.values())]
    short = _short_keys(list(product))
    entries = sweep.scenes or (SweepEntry(),)
    if not sweep.scenes and sweep.base is None:
        raise ConfigError(f"{path}: scenes: the sweep lists no scenes and no base scene")

    tasks: list[Task] = []
    seen: dict[str, str] = {}
    for i, entry in enumerate(entries):
        where = f"scenes[{i}]" if sweep.scenes else "base"
        own = _flatten(entry.set or {})
        for key in own:
            if key in product_keys:
                raise ConfigError(f"{where}.set.{key}: the key is also varied by "
                                  f"product.{product_keys[key]}; fix it in one place only")
        source = entry.config or sweep.base
        try:
            data = read_yaml(here / source) if source is not None else {}
        except ConfigError as exc:
            key = f"{where}.config" if entry.config else "base"
            raise ConfigError(f"{path}: {key}: {exc}") from exc
        for key, value in {**common, **own}.items():
            _set_dotted(data, key, value, f"{where}.set.{key}")
        base_name = entry.name or data.get("name") or "scene"
        if not isinstance(base_name, str):
            raise ConfigError(f"{where}.name: expected a string, got {base_name!r}")
        for combo in combos:
            data_i = json.loads(json.dumps(data))
            for key, value in combo.items():
                if isinstance(value, dict):
                    for sub, item in _flatten(value).items():
                        _set_dotted(data_i, f"{key}.{sub}", item, f"product.{key}")
                else:
                    _set_dotted(data_i, key, value, f"product.{key}")
            data_i = apply_overrides(data_i, list(overrides))
            name = safe_name(base_name)
            if combo:
                name = f"{name}-{_suffix(combo, short)}"
            data_i["name"] = name
            label = f"{where} ({name})"
            try:
                scene = load_into(Scene, data_i)
            except ConfigError as exc:
                raise ConfigError(f"{path}: {label}: {exc}") from exc
            if not scene.continuation.legs:
                raise ConfigError(f"{path}: {label}: continuation.legs: the scene lists no legs "
                                  "to follow")
            if name in seen:
                raise ConfigError(f"{path}: {label}: task name {name!r} is also the name of "
                                  f"{seen[name]}; give the entries distinct names")
            seen[name] = label
            tasks.append(Task(name=name, scene=scene, entry=i, values=combo))
    return Plan(name=safe_name(sweep.name or path.stem), path=path, tasks=tuple(tasks))


# --------------------------------------------------------------------------- numba caches
class _CompileMeter:
    """Counts numba compilations (cache misses) and the seconds they take."""

    def __init__(self):
        from numba.core import event

        class Listener(event.Listener):
            def __init__(inner):
                inner.depth, inner.count, inner.seconds, inner.t0 = 0, 0, 0.0, 0.0

            def on_start(inner, ev):
                if inner.depth == 0:
                    inner.t0 = time.perf_counter()
                    inner.count += 1
                inner.depth += 1

            def on_end(inner, ev):
                inner.depth -= 1
                if inner.depth == 0:
                    inner.seconds += time.perf_counter() - inner.t0

        self._event = event
        self.listener = Listener()

    def __enter__(self):
        self._event.register("numba:compile", self.listener)
        return self.listener

    def __exit__(self, *exc):
        self._event.unregister("numba:compile", self.listener)


_WARM_SCENE = {
    "name": "warm-up",
    "domain": {"r_max": 1.6, "z_length": 1.6},
    "grid": {"m": 16, "n": 16},
    "model": {"eps": 0.1, "beta": 5.9},
    "seed": {"shape": "spheroid"},
    "solver": {"max_steps": 30},
    "continuation": {"legs": [{"to": 5.95}], "step": 0.05, "stability": "points",
                     "eigenvalues": 2, "max_points": 2},
}


def warm_caches(scenes=()) -> dict:
    """Compile (or load) every numba kernel once in this process, so that workers find
    them in the on-disk cache instead of each compiling them on its first task.

    Runs a two-point continuation on a 16 x 16 grid for each grid variant and
    quadrature among ``scenes`` and builds each distinct seed on its own grid; returns
    {"seconds", "compiles", "compile_seconds"}. Best effort: failures are logged only.
    """
    import tempfile

    from .continuation import run_new
    from .scene import grid_for
    from .seeds import build_seed

    start = time.perf_counter()
    kinds = sorted({(s.grid.variant, s.grid.quadrature) for s in scenes}) or [("node", "trapezoid")]
    seeds = {}
    for s in scenes:
        seeds.setdefault(repr((s.seed, s.domain, s.grid, s.model)), s)
    # The warm-up's seeds and solves log what the tasks will log again in their own logs.
    # It may run beside the sweep's own lines (another thread), so only the modules it
    # runs are quietened, not the package's logger.
    quiet = {name: logging.getLogger(name) for name in list(logging.root.manager.loggerDict)
             if name.startswith("vesicle_cli.") and name != __name__}
    levels = {name: logger.level for name, logger in quiet.items()}
    for logger in quiet.values():
        logger.setLevel(max(logger.getEffectiveLevel(), logging.WARNING))
    try:
        with _CompileMeter() as meter, tempfile.TemporaryDirectory(prefix="vesicle-warm-") as tmp:
            for variant, quadrature in kinds:
                data = json.loads(json.dumps(_WARM_SCENE))
                data["grid"].update(variant=variant, quadrature=quadrature)
                try:
                    run_new(load_into(Scene, data), Path(tmp) / f"{variant}-{quadrature}.h5")
                except Exception as exc:  # noqa: BLE001 - a warm-up never stops a sweep
                    log.debug("warm-up continuation (%s, %s): %s", variant, quadrature, exc)
            for s in seeds.values():
                try:
                    build_seed(grid_for(s), s.model, s.seed)
                except Exception as exc:  # noqa: BLE001 - the task will report it
                    log.debug("warm-up seed of %s: %s", s.name, exc)
    finally:
        for name, logger in quiet.items():
            logger.setLevel(levels[name])
    info = {"seconds": time.perf_counter() - start, "compiles": meter.count,
            "compile_seconds": meter.seconds}
    log.debug("numba warm-up: %(compiles)d compilations (%(compile_seconds).1f s), "
              "%(seconds).1f s in all", info)
    return info


# ---------------------------------------------------------------------------- one task
_TASKS_IN_PROCESS = 0
"""How many tasks this (worker) process has started: its first pays imports and loads."""
_COUNT_LOCK = threading.Lock()


class _ThreadFilter(logging.Filter):
    """Keep only the records of one thread: a worker with several threads runs several
    tasks at once, and each task's log must hold its own lines only."""

    def __init__(self):
        super().__init__()
        self.thread = threading.get_ident()

    def filter(self, record):
        return record.thread == self.thread


def _path_length(scene: Scene) -> tuple[float, list[float]]:
    total, start, before = 0.0, scene.model.beta, []
    for leg in scene.continuation.legs:
        before.append(total)
        total += abs(leg.to - start)
        start = leg.to
    return total, before


def _stopper(event_name: str | None, every: float = 2.0):
    """A ``stop_check`` that raises ``Interrupted`` once the sweep's stop event is set.

    Asking the scheduler costs a round trip, so it is asked at most every ``every`` s.
    """
    if event_name is None:
        return None
    from distributed import Event

    from .continuation import Interrupted

    state = {"next": 0.0, "event": None}

    def check():
        now = time.monotonic()
        if now < state["next"]:
            return
        state["next"] = now + every
        try:
            if state["event"] is None:
                state["event"] = Event(event_name)
            stop = state["event"].is_set()
        except Exception as exc:  # no scheduler to ask: keep running rather than fail
            log.debug("stop event unavailable: %s", exc)
            return
        if stop:
            raise Interrupted("the sweep was stopped")

    return check


def _emit(topic: str | None, msg: dict) -> None:
    if topic is None:
        return
    try:
        from distributed import get_worker

        get_worker().log_event(topic, msg)
    except Exception:  # not on a worker (a serial run): nobody is listening
        pass


def run_task(name: str, scene_json: str, out_dir: str, topic: str | None = None,
             stop_event: str | None = None) -> dict:
    """Run (or resume, or skip) one scene's continuation into ``out_dir/name.h5``.

    This is the Dask task; it needs only the package and the shared output folder.
    It never raises: a failure is returned as ``status: failed`` with its reason, so
    one bad scene does not disturb the others.
    """
    global _TASKS_IN_PROCESS
    t0 = time.perf_counter()
    cpu0 = time.thread_time()
    with _COUNT_LOCK:
        _TASKS_IN_PROCESS += 1
        task_in_process = _TASKS_IN_PROCESS
    started = time.time()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.h5"
    result = {"name": name, "status": "failed", "reason": "", "action": "", "points": 0,
              "jumps": 0, "stops": [], "host": socket.gethostname(), "pid": os.getpid(),
              "task_in_process": task_in_process, "started": started}
    handler = logging.FileHandler(out / f"{name}.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s %(message)s"))
    handler.addFilter(_ThreadFilter())
    pkg = logging.getLogger("vesicle_cli")
    # Left at INFO afterwards: a worker with several threads runs several tasks at once,
    # and restoring the level when one ends would silence the others' logs.
    if pkg.getEffectiveLevel() > logging.INFO:
        pkg.setLevel(logging.INFO)
    pkg.addHandler(handler)
    _emit(topic, {"task": name, "event": "start", "time": started})
    try:
        from . import __version__
        from .continuation import Interrupted, run_new, run_resume
        from .storage import RunLock, read_branch

        result["import_seconds"] = time.perf_counter() - t0
        scene = scene_from_json(scene_json)
        total, before = _path_length(scene)
        legs = scene.continuation.legs
        progress = {"next": 0.0, "first": None}

        def callback(point, record):
            now = time.perf_counter()
            if progress["first"] is None:
                progress["first"] = now - t0
            leg = int(record["leg"])
            done = 0.0
            if leg < len(legs) and total > 0:
                leg_start = legs[leg - 1].to if leg > 0 else scene.model.beta
                done = min(1.0, (before[leg] + abs(point.beta - leg_start)) / total)
            log.info("[%-6s leg %d/%d] beta %.5f  %-12s W %.6f  newton %3d  %.2f s/pt  %3.0f%%",
                     record["kind"], leg + 1, len(legs), point.beta, point.shape.name, point.W,
                     point.newton, point.seconds, 100 * done)
            if now >= progress["next"]:
                progress["next"] = now + 10.0
                _emit(topic, {"task": name, "event": "progress", "fraction": done,
                              "time": time.time()})

        stop_check = _stopper(stop_event)
        with _CompileMeter() as meter:
            with RunLock(path):
                if path.exists():
                    result["action"] = "resume"
                    log.info("vesicle %s: sweep task %s on %s pid %d: resuming %s", __version__,
                             name, result["host"], result["pid"], path)
                    summary = run_resume(path, callback, stop_check, scene=scene)
                else:
                    result["action"] = "new"
                    log.info("vesicle %s: sweep task %s on %s pid %d: continuation -> %s",
                             __version__, name, result["host"], result["pid"], path)
                    summary = run_new(scene, path, callback, stop_check)
        result.update(compiles=meter.count, compile_seconds=meter.seconds,
                      first_point_seconds=progress["first"])
        if summary is None:
            result["status"], result["reason"] = "skipped", "finished earlier"
        else:
            result["status"] = "done"
            result["stops"] = [[int(leg), str(reason)] for leg, reason in summary.stops]
        branch = read_branch(path)
        result["points"] = len(branch)
        result["jumps"] = int(sum(1 for k in branch.jumps.get("kind", []) if k == "jump"))
    except Exception as exc:  # noqa: BLE001 - every failure is a result, not a crash
        # by name: the import of continuation (which defines it) may itself have failed
        interrupted = type(exc).__name__ == "Interrupted"
        result["status"] = "interrupted" if interrupted else "failed"
        result["reason"] = str(exc) if interrupted else f"{type(exc).__name__}: {exc}"
        if interrupted:
            log.info("task %s stopped: %s", name, exc)
        else:
            log.error("task %s failed: %s", name, result["reason"], exc_info=True)
    finally:
        result["seconds"] = time.perf_counter() - t0
        # this thread's CPU time: equal to a serial run's unless the work itself differs,
        # whereas the wall time also depends on how many cores are free
        result["cpu_seconds"] = time.thread_time() - cpu0
        if not result["points"] and path.exists():
            try:
                from .storage import read_branch

                result["points"] = len(read_branch(path))
            except Exception:  # noqa: BLE001 - the count is only informative
                pass
        _emit(topic, {"task": name, "event": "end", "time": time.time(),
                      "status": result["status"]})
        log.info("task %s: %s in %.1f s", name, result["status"], result["seconds"])
        pkg.removeHandler(handler)
        handler.close()
    return result


# ------------------------------------------------------------------------ the report
@dataclass
class TaskResult:
    name: str
    file: str
    status: str = "pending"  # pending, running, done, skipped, failed, interrupted
    reason: str = ""
    seconds: float = 0.0
    points: int = 0
    jumps: int = 0
    action: str = ""
    stops: list = field(default_factory=list)
    worker: str = ""
    started: float | None = None
    details: dict = field(default_factory=dict)


@dataclass
class SweepReport:
    name: str
    out_dir: Path
    tasks: list[TaskResult]
    seconds: float = 0.0
    workers: int = 0
    scheduler: str = ""
    dashboard: str = ""
    warm_up: dict = field(default_factory=dict)
    interrupted: bool = False
    timings: dict = field(default_factory=dict)  # seconds of plan, warm_up, cluster, tasks, close

    def count(self, status: str) -> int:
        return sum(1 for t in self.tasks if t.status == status)

    @property
    def failed(self) -> list[TaskResult]:
        """The tasks that failed or were stopped before finishing (truthy if any)."""
        return [t for t in self.tasks if t.status in ("failed", "interrupted", "pending",
                                                      "running")]

    def summary(self) -> str:
        where = f"{self.workers} workers" if self.workers else "no cluster (nothing to run)"
        lines = [f"sweep {self.name}: {len(self.tasks)} tasks in {_duration(self.seconds)} on "
                 f"{where} -> {self.out_dir}"]
        width = max([len(t.name) for t in self.tasks] + [4])
        for t in self.tasks:
            if t.status in ("done", "skipped"):
                what = f"{t.points} points, {t.jumps} jumps"
                if t.status == "done":
                    what += f", {t.seconds:.1f} s" + (" (resumed)" if t.action == "resume" else "")
                    odd = [f"leg {leg + 1}: {why}" for leg, why in t.stops if why != "reached"]
                    if odd:
                        what += "; " + "; ".join(odd)
                else:
                    what += " (finished earlier)"
            else:
                what = t.reason or t.status
            lines.append(f"  {t.status:<11s} {t.name:<{width}s}  {what}")
        counts = [f"{self.count(s)} {s}" for s in ("done", "skipped", "failed", "interrupted",
                                                    "pending") if self.count(s)]
        lines.append(", ".join(counts) + (f"; rerun the same command to resume"
                                          if self.failed else ""))
        return "\n".join(lines)


def _duration(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    if seconds >= 60:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds}s"


def file_state(path: Path, scene: Scene) -> tuple[str, str, int, int]:
    """(state, why, points, jumps) of a task's file; state is new, finished, unfinished,
    unreadable or conflict (the file holds another scene)."""
    from .storage import read_branch

    if not path.exists():
        return "new", "", 0, 0
    try:
        branch = read_branch(path)
    except StorageError as exc:
        return "unreadable", f"{exc}; delete it to start this scene over", 0, 0
    points = len(branch)
    jumps = int(sum(1 for k in branch.jumps.get("kind", []) if k == "jump"))
    if branch.scene.to_json() != scene.to_json():
        return ("conflict", f"{path} holds a different scene (the sweep config or --set "
                            "changed); delete it or choose another --out", points, jumps)
    if "finished" in list(branch.events.get("kind", [])):
        return "finished", "", points, jumps
    return "unfinished", "", points, jumps


def _write_manifest(report: SweepReport, plan: Plan) -> None:
    values = {t.name: t.values for t in plan.tasks}
    data = {
        "format": "vesicle-sweep", "format_version": 1, "name": report.name,
        "config": str(plan.path), "out": str(report.out_dir), "seconds": report.seconds,
        "workers": report.workers, "scheduler": report.scheduler, "dashboard": report.dashboard,
        "warm_up": report.warm_up, "timings": report.timings,
        "interrupted": report.interrupted,
        "counts": {s: report.count(s) for s in ("pending", "running", "done", "skipped", "failed",
                                                 "interrupted")},
        "tasks": [{"name": t.name, "file": t.file, "status": t.status, "action": t.action,
                   "seconds": round(t.seconds, 3), "points": t.points, "jumps": t.jumps,
                   "reason": t.reason, "stops": t.stops, "worker": t.worker,
                   "details": t.details,
                   "values": _jsonable(values.get(t.name, {}))}
                  for t in report.tasks],
    }
    target = report.out_dir / MANIFEST
    tmp = target.with_suffix(".json.part")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n")
    tmp.replace(target)


def _jsonable(value):
    return json.loads(json.dumps(value, default=str))


# --------------------------------------------------------------------------- progress
class _Progress:
    """Counts and an ETA from the tasks that finished in this run.

    Running tasks report their start and, every 10 s, the fraction of their beta path
    done (Dask worker events); a running task's remaining time is estimated from that
    fraction, a pending task's from the mean duration of the finished ones.
    """

    def __init__(self, report: SweepReport, interval: float, level: int):
        self.report = report
        self.interval = interval
        self.level = level
        self.lock = threading.Lock()
        self.fraction: dict[str, float] = {}
        self.durations: list[float] = []
        self.last_line = ""
        self.last_time = 0.0
        self.slots = 1

    def handle(self, event) -> None:
        """Dask topic handler (runs on the client's event loop)."""
        _, msg = event
        with self.lock:
            task = self.by_name().get(msg.get("task"))
            if task is None:
                return
            if msg.get("event") == "start" and task.status == "pending":
                task.status, task.started = "running", float(msg.get("time", time.time()))
            elif msg.get("event") == "progress":
                self.fraction[task.name] = float(msg.get("fraction", 0.0))

    def by_name(self) -> dict[str, TaskResult]:
        return {t.name: t for t in self.report.tasks}

    def eta(self) -> float | None:
        now = time.time()
        mean = sum(self.durations) / len(self.durations) if self.durations else None
        remaining, unknown = 0.0, 0
        for t in self.report.tasks:
            if t.status == "running" and t.started is not None:
                elapsed = now - t.started
                f = self.fraction.get(t.name, 0.0)
                total = elapsed / f if f >= 0.05 else mean
                if total is None:
                    unknown += 1
                else:
                    remaining += max(total - elapsed, 0.0)
            elif t.status == "pending":
                if mean is None:
                    unknown += 1
                else:
                    remaining += mean
        if unknown:
            return None
        return remaining / max(self.slots, 1)

    def line(self, force: bool = False) -> None:
        r = self.report
        with self.lock:
            counts = {s: r.count(s) for s in ("done", "skipped", "running", "failed",
                                              "interrupted", "pending")}
            eta = self.eta()
        total = len(r.tasks)
        text = (f"sweep {r.name}: {counts['done'] + counts['skipped']}/{total} done, "
                f"{counts['running']} running, {counts['failed']} failed, "
                f"{counts['pending']} pending")
        if counts["interrupted"]:
            text += f", {counts['interrupted']} stopped"
        now = time.monotonic()
        if not force and text == self.last_line and now - self.last_time < self.interval:
            return
        eta_text = "" if counts["pending"] + counts["running"] == 0 or r.interrupted else (
            "; eta " + (_duration(eta) if eta is not None else "unknown (no task finished yet)"))
        log.log(self.level, "%s%s", text, eta_text)
        self.last_line, self.last_time = text, now


# ------------------------------------------------------------------------ the driver
def _local_cluster(workers: int):
    import dask
    from distributed import LocalCluster

    env = dict(THREAD_LIMITS)
    if os.environ.get("NUMBA_CACHE_DIR"):
        env["NUMBA_CACHE_DIR"] = os.environ["NUMBA_CACHE_DIR"]
    # worker-saturation 1.0: a one-thread worker holds one task, not two, so a long task
    # never keeps a short one waiting behind it while another worker idles.
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0,
                          "distributed.nanny.pre-spawn-environ": {
                              **dask.config.get("distributed.nanny.pre-spawn-environ", {}),
                              **THREAD_LIMITS}}):
        # preload: each worker imports the package while it starts (seconds of scipy,
        # numba, h5py), in parallel with the client's warm-up, not in its first task
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address="127.0.0.1:8787",
                            scheduler_port=0, env=env, preload=[PRELOAD])


def _client_for(scheduler: str):
    from distributed import Client

    if scheduler.endswith(".json") and Path(scheduler).is_file():
        return Client(scheduler_file=scheduler)
    return Client(scheduler)


def _worker_info(out: str) -> dict:
    import vesicle_cli

    return {"version": vesicle_cli.__version__, "pid": os.getpid(),
            "sees_out": os.path.isdir(out),
            "threads": {k: os.environ.get(k) for k in THREAD_LIMITS},
            "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR")}


def _check_workers(client, out: Path) -> None:
    from . import __version__

    try:
        info = client.run(_worker_info, str(out))
    except Exception as exc:  # workers not up yet (a batch queue): they are checked by use
        log.debug("could not ask the workers: %s", exc)
        return
    for address, w in info.items():
        if not w["sees_out"]:
            log.warning("worker %s does not see the output folder %s; on a cluster it must be "
                        "on a file system shared by the workers, at the same path", address, out)
        if w["version"] != __version__:
            log.warning("worker %s runs vesicle %s, this client %s", address, w["version"],
                        __version__)
        if any(v != "1" for v in w["threads"].values()):
            log.warning("worker %s: %s; start workers with OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 "
                        "OPENBLAS_NUM_THREADS=1 so that they do not oversubscribe the cores",
                        address, " ".join(f"{k}={v}" for k, v in w["threads"].items()))


def _dashboard(client) -> str:
    import importlib.util

    link = client.dashboard_link or ""
    if link and importlib.util.find_spec("bokeh") is None:
        link += " (the dashboard needs bokeh: pip install 'bokeh>=3.1')"
    return link


def run_sweep(config_path, overrides=(), workers: int | None = None,
              scheduler: str | None = None, out_dir=None, quiet: bool = False, *,
              warm: bool = True, progress_interval: float = 30.0,
              stop_timeout: float = 60.0) -> SweepReport:
    """Run every task of a sweep file on Dask; return the report (see ``SweepReport``).

    ``workers`` local worker processes (default: one per core) on loopback, or the
    existing cluster at ``scheduler`` (``tcp://HOST:PORT`` or a scheduler file). Tasks
    whose file is finished are skipped, unfinished files are resumed. On Ctrl-C or
    SIGTERM the running tasks are asked to stop at their next safe point (waiting up to
    ``stop_timeout`` s); their files resume on the next run.
    """
    plan = plan_sweep(config_path, overrides)
    if scheduler is not None and workers is not None:
        raise ConfigError("--workers: not used with --scheduler (the cluster has its own workers)")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers: must be >= 1, got {workers}")
    out = Path(out_dir) if out_dir is not None else Path("runs") / plan.name
    out.mkdir(parents=True, exist_ok=True)
    out = out.resolve()
    t0 = time.perf_counter()
    report = SweepReport(name=plan.name, out_dir=out, tasks=[
        TaskResult(name=t.name, file=f"{t.name}.h5") for t in plan.tasks])
    level = logging.DEBUG if quiet else logging.INFO

    todo = []
    for task, res in zip(plan.tasks, report.tasks):
        state, why, res.points, res.jumps = file_state(out / res.file, task.scene)
        if state == "finished":
            res.status, res.reason = "skipped", "finished earlier"
        elif state in ("unreadable", "conflict"):
            res.status, res.reason = "failed", why
        else:
            todo.append(task)
    log.info("sweep %s: %d tasks (%d finished earlier, %d to run) -> %s", plan.name,
             len(plan.tasks), report.count("skipped"), len(todo), out)
    if not todo:
        report.seconds = time.perf_counter() - t0
        _write_manifest(report, plan)
        return report

    report.timings["plan"] = time.perf_counter() - t0
    # The warm-up runs while the cluster starts (local workers spend that time importing
    # the package, see _local_cluster); tasks are submitted only once it is done, so no
    # worker compiles a kernel the client is compiling.
    warm_thread = None
    if warm:
        def warm_up():
            try:
                report.warm_up = warm_caches([t.scene for t in todo])
            except Exception as exc:  # noqa: BLE001 - workers then compile for themselves
                log.warning("numba warm-up failed: %s", exc)
                report.warm_up = {"error": str(exc)}

        warm_thread = threading.Thread(target=warm_up, name="vesicle-warm-up", daemon=True)
        warm_thread.start()

    from distributed import Event, wait
    from distributed import TimeoutError as DaskTimeout

    cluster = client = None
    stop = _SignalStop()
    dask_log = logging.getLogger("distributed")
    dask_level = dask_log.level
    # distributed logs every connection at INFO; a sweep's own lines are what users read
    dask_log.setLevel(max(dask_level, logging.WARNING))
    try:
        if scheduler is None:
            n = min(workers or _cores(), len(todo))
            cluster = _local_cluster(n)
            from distributed import Client

            client = Client(cluster)
        else:
            client = _client_for(scheduler)
        report.timings["cluster"] = time.perf_counter() - t0 - report.timings["plan"]
        if warm_thread is not None:
            warm_thread.join()
            report.timings["warm_up"] = report.warm_up.get("seconds", 0.0)
            report.timings["warm_wait"] = (time.perf_counter() - t0 - report.timings["plan"]
                                           - report.timings["cluster"])
            if "compiles" in report.warm_up:
                log.info("numba kernels ready (%d compiled, %.1f s) for the workers to load",
                         report.warm_up["compiles"], report.warm_up["seconds"])
        report.scheduler = client.scheduler.address
        report.dashboard = _dashboard(client)
        _check_workers(client, out)
        report.workers = len(client.nthreads())
        log.info("dask scheduler %s, %d workers", report.scheduler, report.workers)
        if report.dashboard:
            log.info("dask dashboard: %s", report.dashboard)

        token = os.urandom(4).hex()
        topic = f"vesicle-sweep-{token}"
        stop_name = f"vesicle-sweep-stop-{token}"
        progress = _Progress(report, progress_interval, level)
        client.subscribe_topic(topic, progress.handle)
        stop_event = Event(stop_name, client=client)
        results = {t.name: r for t, r in zip(plan.tasks, report.tasks)}
        futures = {}
        for task in sorted(todo, key=lambda t: -t.cost()):
            future = client.submit(run_task, task.name, task.scene.to_json(), str(out), topic,
                                   stop_name, key=f"vesicle-{task.name}-{token}", pure=False,
                                   priority=int(min(task.cost(), 2 ** 30)), retries=0)
            futures[future] = task.name
        _write_manifest(report, plan)
        pending = set(futures)
        t_run = time.perf_counter()
        with stop:
            while pending:
                progress.slots = max(sum(client.nthreads().values()), 1)
                if stop.requested and not report.interrupted:
                    report.interrupted = True
                    log.warning("stopping: the running tasks finish their current point "
                                "(up to %.0f s); rerun the sweep to resume them", stop_timeout)
                    stop_event.set()
                    deadline = time.monotonic() + stop_timeout
                    # tasks not started yet are dropped rather than started to stop at once
                    with progress.lock:
                        waiting = [f for f in pending if results[futures[f]].status == "pending"]
                        for f in waiting:
                            results[futures[f]].status = "interrupted"
                            results[futures[f]].reason = "not started (the sweep was stopped)"
                    client.cancel(waiting)
                    pending -= set(waiting)
                if report.interrupted and time.monotonic() > deadline:
                    break
                try:
                    done, pending = wait(pending, timeout=1.0, return_when="FIRST_COMPLETED")
                except DaskTimeout:
                    done = set()
                for future in done:
                    _collect(future, results[futures[future]], progress)
                if done:
                    _write_manifest(report, plan)
                progress.line(force=bool(done))
        report.timings["tasks"] = time.perf_counter() - t_run
        for future in pending:
            future.cancel()
        with progress.lock:
            for res in report.tasks:
                if res.status in ("pending", "running") and report.interrupted:
                    res.status, res.reason = "interrupted", "the sweep was stopped"
        client.unsubscribe_topic(topic)
    finally:
        t_close = time.perf_counter()
        if client is not None:
            client.close()
        if cluster is not None:
            # a worker that takes over 4 s to exit (a loaded machine) is killed with a
            # warning; its tasks are over and its files closed, so the warning is noise
            nanny_log = logging.getLogger("distributed.nanny")
            nanny_level = nanny_log.level
            nanny_log.setLevel(logging.ERROR)
            try:
                cluster.close()
            finally:
                nanny_log.setLevel(nanny_level)
        dask_log.setLevel(dask_level)
        report.timings["close"] = time.perf_counter() - t_close
    report.seconds = time.perf_counter() - t0
    _write_manifest(report, plan)
    return report


def _collect(future, res: TaskResult, progress: _Progress) -> None:
    try:
        value = future.result()
    except Exception as exc:  # the worker died or the task could not be run at all
        value = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
    with progress.lock:
        res.status = value.get("status", "failed")
        res.reason = value.get("reason", "")
        res.seconds = float(value.get("seconds", 0.0))
        res.points = int(value.get("points", 0))
        res.jumps = int(value.get("jumps", 0))
        res.action = value.get("action", "")
        res.stops = value.get("stops", [])
        res.worker = f"{value.get('host', '')}:{value.get('pid', '')}".strip(":")
        res.details = {k: value[k] for k in ("cpu_seconds", "import_seconds",
                                             "first_point_seconds", "compiles",
                                             "compile_seconds", "task_in_process") if k in value}
        if res.status == "done":
            progress.durations.append(res.seconds)
    if res.status == "failed":
        log.warning("task %s failed: %s", res.name, res.reason)
    else:
        log.log(progress.level, "task %s: %s in %.1f s (%d points, %d jumps)", res.name,
                res.status, res.seconds, res.points, res.jumps)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


class _SignalStop:
    """SIGINT/SIGTERM ask for a graceful stop; a second signal stops at once."""

    def __init__(self):
        self.requested = False
        self.previous = {}

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        import signal

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        import signal

        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        self.previous = {}


def run_serial(plan: Plan, out_dir, callback=None) -> dict[str, dict]:
    """Each task's continuation in this process, one after the other (for comparisons and
    benchmarks); returns {name: {"seconds", "cpu_seconds", "status"}}."""
    from .continuation import run_new

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for task in plan.tasks:
        t0, cpu0, status = time.perf_counter(), time.thread_time(), "done"
        try:
            run_new(task.scene, out / f"{task.name}.h5", callback)
        except VesicleError as exc:
            log.warning("serial %s failed: %s", task.name, exc)
            status = f"failed: {exc}"
        runs[task.name] = {"seconds": time.perf_counter() - t0,
                           "cpu_seconds": time.thread_time() - cpu0, "status": status}
    return runs


__all__ = ["Plan", "SweepReport", "SweepSettings", "Task", "TaskResult", "file_state",
           "plan_sweep", "run_serial", "run_sweep", "run_task", "safe_name", "warm_caches"]
