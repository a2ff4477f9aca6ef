"""bench_engine.py and bench_linear.py run in --quick mode and write well-formed JSON (no
timing checks: timings belong in docs/performance.md, not in assertions). The other scripts,
and the generated doc tables, are checked in tests/test_benchmarks.py."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from helpers import check_doc, script_environment

REPO = Path(__file__).resolve().parent.parent
BENCHMARKS = REPO / "benchmarks"


def run_script(name: str, out: Path, *extra: str) -> dict:
    proc = subprocess.run([sys.executable, str(BENCHMARKS / name), "--quick", "--out", str(out),
                           *extra], capture_output=True, text=True, cwd=REPO, timeout=600,
                          env=script_environment())
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip(), "the benchmark printed nothing"
    return json.loads(out.read_text())  # strict enough: allow_nan=False on writing


def test_bench_engine_quick(tmp_path):
    report = run_script("bench_engine.py", tmp_path / "engine.json", "--no-baseline")
    assert {"machine", "command", "grids", "compile", "solvers"} <= report.keys()
    assert report["machine"]["nproc"] >= 1
    assert "cached" in report["compile"]
    grid = report["grids"]["50"]
    assert {"operations", "relaxation", "resolve", "unknowns"} <= grid.keys()
    assert "baseline" not in grid
    for state in ("seed", "converged"):
        ops = grid["operations"][state]
        for key in ("gradient", "hessian_assembly"):
            assert {"best", "median", "repeats"} <= ops[key].keys()
        for method in report["solvers"]:
            entry = ops["solvers"][method]
            for key in ("factorization", "sparse_solve", "woodbury_solve", "newton_iteration"):
                assert entry[key]["best"] > 0.0
            assert entry["assembly_over_newton"] > 0.0
            assert entry["gradients_per_newton_iteration"] >= 1
            assert set(entry["breakdown"]) == {"hessian_assembly", "factorization",
                                               "woodbury_solve", "gradients", "other"}
    for method in report["solvers"]:
        relaxation = grid["relaxation"][method]
        assert relaxation["converged"]
        assert relaxation["newton_steps"] > 0
        for direction in ("beta_up", "beta_down"):
            resolve = grid["resolve"][method][direction]
            for variant in ("scene_settings", "dt_initial_from_previous"):
                assert {"seconds", "newton_steps", "converged", "bending_change",
                        "field_change"} <= resolve[variant].keys()
    check_doc("performance.md", "engine-operations", "bench_engine.py", report["fingerprint"],
              "python benchmarks/bench_engine.py --doc --no-baseline")


def test_bench_linear_quick(tmp_path):
    report = run_script("bench_linear.py", tmp_path / "linear.json")
    assert {"machine", "command", "grids", "solvers"} <= report.keys()
    grid = report["grids"]["50"]
    assert set(grid) == {"seed", "converged", "baseline_seed"}
    for data in grid.values():
        assert data["reference"] in data["solvers"]
        for method in ("superlu", "splu_default") + (("pardiso",) if "pardiso" in report["solvers"] else ()):
            entry = data["solvers"][method]
            assert {"factorization", "sparse_solve", "woodbury_solve", "full_residual",
                    "full_difference"} <= entry.keys()
        # cg may legitimately fail on an indefinite matrix; then it says why
        assert "factorization" in data["solvers"]["cg"] or "error" in data["solvers"]["cg"]


def test_bench_integrity_quick(tmp_path):
    report = run_script("bench_integrity.py", tmp_path / "integrity.json")
    assert {"machine", "command", "grids", "points", "repeats"} <= report.keys()
    for grid in report["grids"]:
        assert set(grid["median_cpu_seconds_per_point"]) == {
            "write checked", "write unchecked", "read checked", "read unchecked"}
        assert min(grid["bytes"].values()) > 0


def test_bench_landscape_quick(tmp_path):
    report = run_script("bench_landscape.py", tmp_path / "landscape.json")
    assert report["part"] == "torus (quick)"
    (entry,) = report["setups"].values()
    assert entry["factorisations"] > 0 and entry["cpu"] > 0 and entry["units"] > 0
    assert {"numpy", "scipy", "numba"} <= entry["versions"].keys()
    # every history row has the header's columns
    sys.path.insert(0, str(BENCHMARKS))
    import bench_landscape

    (row,) = bench_landscape.history_rows(report["setups"], report["part"], 1,
                                          tuple(report["load_1min"]), report["date"])
    assert row.count(" | ") == bench_landscape.HEADER.splitlines()[0].count(" | ")


def test_bench_step_control_quick(tmp_path):
    report = run_script("bench_step_control.py", tmp_path / "steps.json", "--work",
                        str(tmp_path / "work"))
    assert list(report) == ["old (3, 0.3, no stall)", "default"]
    for (run,) in report.values():
        assert run["factorisations"] > 0 and run["points"] > 0 and run["covered"] > 0.5
        assert any(s.startswith("LP ") for s in run["special"])  # the tutorial's folds


def test_bench_methods_quick(tmp_path):
    report = run_script("bench_methods.py", tmp_path / "methods.json", "--work",
                        str(tmp_path / "work"))
    assert list(report) == ["penalty natural (version 1)", "natural, one loop",
                            "arclength, one loop"]
    for (run,) in report.values():
        assert run["factorisations"] > 0 and run["points"] > 0
        assert sum(s.startswith("JP ") for s in run["special"]) == 2  # the tutorial's jumps
    for name in ("natural, one loop", "arclength, one loop"):  # the loop locates the folds
        (run,) = report[name]
        assert sum(s.startswith("LP ") for s in run["special"]) >= 2
