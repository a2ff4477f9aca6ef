"""A straightforward implementation of the paper's algorithm, as the speed baseline.

Du, Liu, Wang (2004), Section 3 and Appendix A, steps 1-6, read literally:

* backward-Euler steps of the gradient flow in the *identity* metric: each step solves
  grad E_h(u) + 2 (u - u_old) / dt = 0 by Newton's method with the matrix
  Hess E_h(u) + 2 I / dt (Appendix A, step 3);
* the Hessian is the full Hessian of the penalised energy (3.1), i.e. Hess S weighted
  by 2 M2 (S - beta), however large and indefinite that makes it;
* a fixed Newton tolerance; more than ``newton_max`` (5) iterations, or a non-finite
  iterate, halves dt and restarts the step; fewer than ``newton_min`` (3) doubles dt
  (step 5);
* stop when the gradient norm reaches the same tolerance as ``vesicle_cli.solver.relax``.

Each linear system goes to SciPy's ``splu`` with its defaults (COLAMD ordering, partial
pivoting). The rank-2 (3 with the centroid pin) penalty part U C U^T of the Hessian is
dense, so it is applied by the Woodbury identity on top of the sparse LU: forming it
would make a 10^4 x 10^4 dense matrix at 100x100, which no straightforward code would
hand to a sparse solver. The paper used ICC-PCG instead; ``bench_linear.py`` compares
those solvers on the same matrices.

What it deliberately lacks, compared with ``relax``: the mass metric, the primal-dual
area multiplier, the second-order area correction, the switch to plain Newton near the
minimum, the energy-decrease check and the tolerance relative to the current residual.
The energy, gradient and Hessian are ours (``Problem``), since they are the paper's
discrete energy: the baseline measures the algorithm, not the kernels.

    python benchmarks/baseline.py --grid 100 --max-seconds 600 [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vesicle_cli.energy import Problem
from vesicle_cli.errors import SolverError
from vesicle_cli.linear import LowRankSolver

REPO = Path(__file__).resolve().parent.parent
FIG1 = REPO / "configs" / "paper-fig1.yaml"


@dataclass
class BaselineResult:
    converged: bool
    reason: str  # "converged", "max_seconds", "max_steps" or "dt_min"
    seconds: float
    cpu_seconds: float  # process CPU time: less sensitive than wall time to a shared machine
    newton_steps: int  # all Newton iterations (= LU factorisations), rejected steps included
    steps: int  # accepted backward-Euler steps
    rejected_steps: int  # steps restarted with dt / 2
    gradient_norm: float
    tolerance: float
    bending: float  # W at the last accepted state
    energy: float
    energy_increases: int  # accepted steps that raised E (the scheme does not check)
    last_dt: float
    dt_initial: float
    inner_tolerance: float
    u: np.ndarray = field(repr=False, default=None)
    progress: list = field(repr=False, default_factory=list)  # (seconds, |grad E|, W, dt, Newton) per accepted step

    def summary(self, max_points: int = 50) -> dict:
        """The figures, with the trace thinned to about ``max_points`` (last one kept)."""
        data = asdict(self)
        data.pop("u")
        stride = max(1, len(self.progress) // max_points)
        data["progress"] = self.progress[::stride] + self.progress[-1:]
        return data


class _DefaultSuperLU:
    """SciPy's splu with its default options, as a factor for ``LowRankSolver``."""

    def __init__(self, matrix: sp.spmatrix):
        self.lu = spla.splu(matrix.tocsc())

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self.lu.solve(b)


def weighted_norm(g: np.ndarray, weights: np.ndarray) -> float:
    """The gradient norm ``relax`` stops on, sqrt(sum g^2 / w) (an L2 norm of dE/dphi)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sqrt(np.sum(g * g / weights)))


def identity_dt(problem: Problem, dt_mass_metric: float) -> float:
    """The identity-metric step equivalent to ``dt_mass_metric`` of ``relax`` at the mean
    quadrature weight (``relax`` adds 2 w / dt to the Hessian, the paper 2 / dt)."""
    return dt_mass_metric / float(np.mean(problem.grid.weights))


def naive_relax(problem: Problem, u0: np.ndarray, *, tolerance: float = 1e-6,
                inner_tolerance: float | None = None, dt_initial: float | None = None,
                newton_min: int = 3, newton_max: int = 5, dt_min: float = 1e-14,
                max_steps: int = 1_000_000, max_seconds: float = 600.0) -> BaselineResult:
    """Relax ``u0`` by the paper's algorithm.

    ``tolerance`` is relative to max(1, W(u0)), exactly as ``SolverSettings.tolerance``;
    ``inner_tolerance`` (same scaling, default: ``tolerance``) is the fixed Newton
    tolerance on |grad E + 2 (u - u_old) / dt|; ``dt_initial`` defaults to ``relax``'s
    first step (1e-4) converted to the identity metric.
    """
    start = time.perf_counter()
    cpu_start = time.process_time()
    weights = problem.grid.weights
    u = np.array(u0, dtype=np.float64, copy=True).reshape(problem.grid.shape)
    grad = problem.gradient(u)
    scale = max(1.0, float(grad.parts.bending))
    tol = tolerance * scale
    inner_tol = (tolerance if inner_tolerance is None else inner_tolerance) * scale
    dt = identity_dt(problem, 1e-4) if dt_initial is None else dt_initial
    dt0 = dt
    gnorm = weighted_norm(grad.total, weights)
    newton_steps = steps = rejected = increases = 0
    progress = [(0.0, gnorm, float(grad.parts.bending), dt, 0)]
    reason = "converged" if gnorm <= tol else "max_steps"
    diagonal = sp.identity(u.size, format="csr")

    def out_of_time() -> bool:
        return time.perf_counter() - start > max_seconds

    while gnorm > tol and steps < max_steps:
        if out_of_time():
            reason = "max_seconds"
            break
        v, g_v = u, grad
        solved = False
        iterations = 0
        while iterations < newton_max:
            iterations += 1
            newton_steps += 1
            hess = problem.hessian(v, g_v)
            matrix = hess.sparse + (2.0 / dt) * diagonal
            rhs = g_v.total + 2.0 * (v - u) / dt
            try:
                lin = LowRankSolver(_DefaultSuperLU(matrix), hess.low_rank, hess.coef)
                v = v - lin.solve(rhs.ravel()).reshape(v.shape)
            except (RuntimeError, SolverError):  # exactly singular LU, singular capacitance
                break
            if not np.all(np.isfinite(v)):
                break
            g_v = problem.gradient(v)
            residual = weighted_norm(g_v.total + 2.0 * (v - u) / dt, weights)
            if residual <= inner_tol:
                solved = True
                break
            if out_of_time():
                break
        if not solved:
            if out_of_time():
                reason = "max_seconds"
                break
            rejected += 1
            dt *= 0.5
            if dt < dt_min:
                reason = "dt_min"
                break
            continue
        if g_v.parts.total > grad.parts.total:
            increases += 1
        u, grad = v, g_v
        steps += 1
        gnorm = weighted_norm(grad.total, weights)
        progress.append((time.perf_counter() - start, gnorm, float(grad.parts.bending), dt, iterations))
        if iterations < newton_min:
            dt *= 2.0
    converged = gnorm <= tol
    if converged:
        reason = "converged"
    return BaselineResult(
        converged=converged, reason=reason, seconds=time.perf_counter() - start,
        cpu_seconds=time.process_time() - cpu_start,
        newton_steps=newton_steps, steps=steps, rejected_steps=rejected, gradient_norm=gnorm,
        tolerance=tol, bending=float(grad.parts.bending), energy=float(grad.parts.total),
        energy_increases=increases, last_dt=dt, dt_initial=dt0, inner_tolerance=inner_tol, u=u,
        progress=progress)


def fig1_problem(grid_size: int, overrides=()):
    """(scene, problem, seed) of the Fig. 1 case on a grid_size x grid_size grid."""
    from vesicle_cli.config import load_scene
    from vesicle_cli.scene import grid_for, problem_for
    from vesicle_cli.seeds import build_seed

    scene = load_scene(FIG1, [f"grid.m={grid_size}", f"grid.n={grid_size}", *overrides])
    grid = grid_for(scene)
    u0, info = build_seed(grid, scene.model, scene.seed)
    return scene, problem_for(scene, grid, float(info.centre)), u0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=100, help="m = n (domain 2 x 2)")
    parser.add_argument("--max-seconds", type=float, default=600.0, help="wall-clock cap")
    parser.add_argument("--inner-tolerance", type=float, default=None,
                        help="fixed Newton tolerance, relative to max(1, W(seed)) "
                             "(default: the outer tolerance)")
    parser.add_argument("--compare", action=argparse.BooleanOptionalAction, default=True,
                        help="also run relax (auto linear solver) and compare W")
    parser.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    args = parser.parse_args(argv)

    scene, problem, u0 = fig1_problem(args.grid)
    problem.gradient(u0)  # numba warm-up, not part of the timing
    result = naive_relax(problem, u0, tolerance=scene.solver.tolerance,
                         inner_tolerance=args.inner_tolerance, max_seconds=args.max_seconds)
    report = {"grid": args.grid, "baseline": result.summary()}
    print(f"baseline {args.grid}x{args.grid}: {result.reason} after {result.seconds:.1f} s, "
          f"{result.newton_steps} Newton iterations, {result.steps} steps "
          f"({result.rejected_steps} rejected), |grad E| = {result.gradient_norm:.3e} "
          f"(tolerance {result.tolerance:.3e}), W = {result.bending:.8f}")
    if args.compare:
        from vesicle_cli.solver import relax

        cpu = time.process_time()
        ours = relax(problem, u0, scene.solver)
        cpu = time.process_time() - cpu
        report["relax"] = {"seconds": ours.seconds, "cpu_seconds": cpu,
                           "newton_steps": ours.newton_steps,
                           "bending": float(problem.parts(ours.u).bending),
                           "converged": ours.converged, "linear_solver": ours.linear_solver}
        report["ratio"] = result.seconds / ours.seconds
        report["cpu_ratio"] = result.cpu_seconds / cpu
        report["bending_difference"] = result.bending - report["relax"]["bending"]
        print(f"relax ({ours.linear_solver}): {ours.seconds:.2f} s, {ours.newton_steps} Newton "
              f"iterations, W = {report['relax']['bending']:.8f}; time ratio "
              f"{report['ratio']:.1f} (CPU {report['cpu_ratio']:.1f})"
              f"{'' if result.converged else ' (lower bounds)'}, "
              f"W difference {report['bending_difference']:.3e}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(json_safe(report), indent=2, allow_nan=False) + "\n")
    return 0


def json_safe(value):
    """JSON has no inf/nan: they become null (numpy scalars become Python numbers)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


if __name__ == "__main__":
    sys.exit(main())
