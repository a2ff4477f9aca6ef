"""What a continuation point costs: the arclength driver (exact constraints) against the
natural-parameter penalty driver, on the same scene and the same stretch of its branch, in
one process (issue 10's targets: a warm point needs at most 3 sparse factorisations and at
most 15 ms of everything else, i.e. diagnostics, classification, storage and logging).

    python benchmarks/bench_arclength.py                      # torus, 100 x 100, 6.9 -> 5.6
    python benchmarks/bench_arclength.py --grid 50 --to 6.2    # a quick look
    python benchmarks/bench_arclength.py --out benchmarks/out/arclength.json --doc docs/performance.md

Per point: the sparse factorisations (failed attempts charged to the point reached after
them; for the natural driver its stability analysis's included, as it ships), the seconds
of the solver, and the seconds of everything else, measured around the driver's recording
of the point (diagnostics, classification, the HDF5 row and field, the callback). Both
drivers run with the best linear solver available (PARDISO when installed) and write a
branch file; the natural driver runs twice, with its defaults (eigenvalues at every point,
the stability the arclength driver gets from its factorisation for nothing) and with
``stability: jumps`` (no eigenvalues, its cheapest). The last row is the one loop's natural
method (a version-2 scene: a step in beta, KKT Newton at fixed beta, the Morse index from
the factorisation as arclength has it). Warm points exclude each run's first.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import vesicle  # noqa: E402
from vesicle.continuation import natural as continuation
from vesicle.continuation import pseudo_arclength as arclength_driver  # noqa: E402
from vesicle.models.phasefield import linear


class Meter:
    """Times a driver's recording of each point and counts its factorisations."""

    def __init__(self):
        self.record_seconds: list[float] = []
        self.factorizations: list[int] = []
        self.solve_seconds: list[float] = []
        self._count = 0

    def wrap(self, cls, method: str):
        original = getattr(cls, method)
        meter = self

        def timed(self, *args, **kwargs):
            start = time.perf_counter()
            out = original(self, *args, **kwargs)
            meter.record_seconds.append(time.perf_counter() - start)
            return out

        setattr(cls, method, timed)
        return lambda: setattr(cls, method, original)


def count_factorizations(meter: Meter):
    """Count every sparse factorisation (both drivers go through linear.Factorizer)."""
    original = linear.Factorizer.__call__

    def counted(self, matrix):
        meter._count += 1
        return original(self, matrix)

    linear.Factorizer.__call__ = counted
    return lambda: setattr(linear.Factorizer, "__call__", original)


def run(scene, label: str, recorder) -> dict:
    meter = Meter()
    undo = [meter.wrap(*recorder), count_factorizations(meter)]
    marks = []

    def callback(point, record):
        marks.append((meter._count, point.seconds, record["kind"]))

    try:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            branch = vesicle.continue_branch(scene, path=Path(tmp) / "b.h5", callback=callback)
            wall = time.perf_counter() - start
    finally:
        for u in undo:
            u()
    counts = [b - a for (a, _, _), (b, _, _) in zip(marks, marks[1:])]
    kinds = [k for _, _, k in marks[1:]]
    warm = [c for c, k in zip(counts, kinds) if k == "step"]
    other = meter.record_seconds[1:]
    solve = [s for _, s, k in marks[1:] if k == "step"]
    return {
        "label": label, "points": len(branch), "wall_seconds": wall,
        "beta": [float(branch.points["beta"].min()), float(branch.points["beta"].max())],
        "factorizations_per_point": summary(warm),
        "solve_seconds_per_point": summary(solve),
        "other_ms_per_point": summary([1e3 * x for x in other]),
        "seconds_per_point": wall / max(len(branch) - 1, 1),
        "unstable_points": int((branch.points["stable"] == 0).sum()),
    }


def summary(values) -> dict:
    if not values:
        return {}
    values = sorted(values)
    return {"median": statistics.median(values), "mean": statistics.fmean(values),
            "min": values[0], "max": values[-1], "p90": values[int(0.9 * (len(values) - 1))]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="torus")
    ap.add_argument("--grid", type=int, default=100, help="grid.m (grid.n follows the domain)")
    ap.add_argument("--to", type=float, default=5.6, help="the leg's end")
    ap.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    ap.add_argument("--doc", type=Path, default=None, help="write the table into this doc")
    args = ap.parse_args()
    base = vesicle.load_scene(args.config)
    n = round(args.grid * base.domain.z_length / base.domain.r_max)
    common = [f"grid.m={args.grid}", f"grid.n={n}", f"continuation.legs=[{{to: {args.to}}}]",
              "continuation.max_points=400"]
    exact = vesicle.load_scene(args.config, [*common, "continuation.method=arclength",
                                             "model.constraints=exact"])
    natural = vesicle.load_scene(args.config, [*common, "continuation.stability=points"])
    cheap = vesicle.load_scene(args.config, [*common, "continuation.stability=jumps"])
    loop_natural = vesicle.load_scene(args.config, [*common, "version=2",
                                                    "continuation.method=natural"])
    load = os.getloadavg()[0]
    rows = [run(exact, "arclength, exact constraints",
                (arclength_driver.ArclengthDriver, "_record")),
            run(natural, "natural, penalties (stability at every point)",
                (continuation.Continuation, "_record")),
            run(cheap, "natural, penalties (stability: jumps)",
                (continuation.Continuation, "_record")),
            run(loop_natural, "natural on the one loop, exact constraints (version 2)",
                (arclength_driver.ArclengthDriver, "_record"))]
    result = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
              "command": " ".join(["python", "benchmarks/bench_arclength.py", *sys.argv[1:]]),
              "load_1min": [load, os.getloadavg()[0]], "scene": args.config,
              "grid": [args.grid, n], "linear_solver": linear.resolve_method("auto"),
              "runs": rows}
    for row in rows:
        f, o = row["factorizations_per_point"], row["other_ms_per_point"]
        print(f"{row['label']:48s} {row['points']:4d} points  factorisations/point median "
              f"{f.get('median', 0):.0f} (max {f.get('max', 0):.0f})  other median "
              f"{o.get('median', 0):.1f} ms (p90 {o.get('p90', 0):.1f})  "
              f"{row['seconds_per_point']:.3f} s/point")
    ratio = rows[2]["seconds_per_point"] / rows[0]["seconds_per_point"]
    print(f"seconds per point, natural (jumps) / arclength: {ratio:.2f}")
    result["ratio_natural_jumps_over_arclength"] = ratio
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1))
    if args.doc:
        write_doc(args.doc, result)
    return 0


def write_doc(path: Path, result: dict) -> None:
    begin, end = "<!-- bench_arclength: begin -->", "<!-- bench_arclength: end -->"
    lines = [begin, f"`{result['command']}` ({result['date']}, {result['linear_solver']}, "
             f"load {result['load_1min'][0]:.1f} -> {result['load_1min'][1]:.1f} on "
             f"{os.cpu_count()} cores; scene {result['scene']} at "
             f"{result['grid'][0]} x {result['grid'][1]}):", "",
             "| driver | points | factorisations per warm point (median, max) | other ms per "
             "point (median, p90) | s per point |", "| --- | --- | --- | --- | --- |"]
    for row in result["runs"]:
        f, o = row["factorizations_per_point"], row["other_ms_per_point"]
        lines.append(f"| {row['label']} | {row['points']} | {f.get('median', 0):.0f}, "
                     f"{f.get('max', 0):.0f} | {o.get('median', 0):.1f}, {o.get('p90', 0):.1f} "
                     f"| {row['seconds_per_point']:.3f} |")
    lines += ["", f"Seconds per point, natural (stability: jumps) over arclength: "
              f"{result['ratio_natural_jumps_over_arclength']:.2f}.", end]
    text = path.read_text()
    if begin in text:
        head, _, rest = text.partition(begin)
        _, _, tail = rest.partition(end)
        text = head + "\n".join(lines) + tail
    else:
        text = text.rstrip() + "\n\n" + "\n".join(lines) + "\n"
    path.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
