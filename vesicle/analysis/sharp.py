"""The sharp-interface limit: e(eps, h) extrapolated to eps, h -> 0 (docs/sharp.md).

Two layers.

* ``extrapolate`` fits values measured at several interface widths eps and meshes h to
  e0 + a linear combination of the terms of ``TERMS`` and returns e0 with an uncertainty that
  includes leave-one-level-out changes; the references of ``vesicle trade`` and of
  benchmarks/sharp_reference.py use it.
* ``SharpEstimator`` estimates, for one converged state, the sharp-interface reduced energy
  of the same (alpha, beta) from a few extra warm-started solves of the same volume and area
  at nearby (eps, h) on a box fitted to the body (mirrored when the body is z-symmetric).
  It returns a frozen ``SharpResult``: e, v, their uncertainties, or the reason it refused.
  ``sharp_limit`` is the one-call form ``vesicle continue`` uses.

Every solve's energy enters the fits *corrected* (``corrected_energy``) for two effects that
are not sharp-interface physics and would bend the fits (docs/sharp.md, "Corrections"):
the penalty's offset of V and S from alpha and beta (the envelope theorem moves W back to the
exact constraints), and the energy of the far field, where the volume multiplier pulls phi
off -1 by lambda_V eps^3 / (8 kappa) over the whole box.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from vesicle.analysis.regrid import (
    MARGIN,
    centroid,
    fitted_grid,
    level,
    transfer,
    zero_extent,
)
from vesicle.errors import SolverError

log = logging.getLogger(__name__)


# ========================================================================= extrapolation
TERMS = {
    "eps": lambda eps, h: eps,
    "eps2": lambda eps, h: eps ** 2,
    "eps3": lambda eps, h: eps ** 3,
    "eps4": lambda eps, h: eps ** 4,
    "r2": lambda eps, h: (h / eps) ** 2,
    "r4": lambda eps, h: (h / eps) ** 4,
    "r6": lambda eps, h: (h / eps) ** 6,
    "h2": lambda eps, h: h ** 2,
    "h2r2": lambda eps, h: h ** 2 * (h / eps) ** 2,
}
"""Basis functions of the fits; r = h/eps (docs/sharp.md, 'The fit')."""


@dataclass
class Fit:
    """A least-squares fit value(eps, h) = e0 + sum_k c_k term_k(eps, h)."""

    terms: tuple[str, ...]
    coefficients: dict
    e0: float
    sigma: float  # standard error of e0 from the residuals (nan without a spare point)
    spread: float  # largest |change of e0| when one eps level or one h/eps level is left out
    points: int
    rms: float
    model: float = math.nan  # largest |change of e0| when one term of EXTENSIONS is added

    @property
    def uncertainty(self) -> float:
        """sigma, spread and model combined in quadrature (any may be nan)."""
        parts = [x for x in (self.sigma, self.spread, self.model) if np.isfinite(x)]
        return float(math.sqrt(sum(x * x for x in parts))) if parts else math.nan

    def predict(self, eps, h):
        eps, h = np.asarray(eps, float), np.asarray(h, float)
        out = np.full(np.broadcast(eps, h).shape, self.e0)
        for name in self.terms:
            out = out + self.coefficients[name] * TERMS[name](eps, h)
        return out

    def as_dict(self) -> dict:
        return {"terms": list(self.terms), "coefficients": self.coefficients, "e0": self.e0,
                "sigma": self.sigma, "spread": self.spread, "model": self.model,
                "uncertainty": self.uncertainty, "points": self.points, "rms": self.rms}


def _design(eps, h, terms) -> np.ndarray:
    return np.column_stack([np.ones_like(eps)] + [TERMS[t](eps, h) for t in terms])


def _lstsq(eps, h, values, terms):
    a = _design(eps, h, terms)
    coef, *_ = np.linalg.lstsq(a, values, rcond=None)
    resid = values - a @ coef
    dof = len(values) - a.shape[1]
    sigma = rms = math.nan
    if dof > 0:
        s2 = float(resid @ resid) / dof
        rms = math.sqrt(s2)
        cov = s2 * np.linalg.pinv(a.T @ a)
        sigma = float(math.sqrt(max(cov[0, 0], 0.0)))
    elif dof == 0:
        rms = 0.0
    return coef, sigma, rms, np.linalg.matrix_rank(a) == a.shape[1]


AMPLIFICATION = 10.0
"""A leave-one-level-out or one-term-more fit counts in ``Fit.spread`` / ``Fit.model`` only if
its e0 weighs the data at most this many times more than the full fit's (||w|| of e0 = w.y):
a subset that barely determines its terms moves e0 by noise, not by model error."""


def _weights(eps, h, terms) -> np.ndarray:
    return np.linalg.pinv(_design(eps, h, terms))[0]


def _well_posed(eps, h, terms, reference: float | None = None) -> bool:
    """The fit determines its terms (and, given the full fit's ||w||, amplifies the data at
    most ``AMPLIFICATION`` times more)."""
    a = _design(eps, h, terms)
    if a.shape[0] < a.shape[1] or np.linalg.matrix_rank(a) < a.shape[1]:
        return False
    if np.linalg.cond(a / np.linalg.norm(a, axis=0)) >= 1e8:
        return False
    if reference is None:
        return True
    return float(np.linalg.norm(_weights(eps, h, terms))) <= AMPLIFICATION * reference


EXTENSIONS = ("eps3", "eps4", "r4", "r6", "h2", "h2r2")
"""Terms ``extrapolate`` adds one at a time to test its model (``Fit.model``)."""


def extrapolate(eps, h, values, terms=("eps2",), min_dof: int = 0) -> Fit:
    """Fit ``values`` at (eps, h) to e0 + sum of ``terms`` and return e0 (eps, h -> 0).

    Terms are dropped from the end of the list until the fit has ``min_dof`` spare points
    and a full-rank design. ``sigma`` is the least-squares standard error of e0; ``spread``
    the largest change of e0 when the points of one eps, or of one h/eps, are left out
    (each subset that still determines every term); ``model`` the largest change when one
    term of ``EXTENSIONS`` is added while a point stays spare. Spread and model are the
    model's error, which the residuals of a fit that has absorbed it into its coefficients
    do not show (docs/sharp.md, 'Honest references').
    """
    eps = np.asarray(eps, dtype=float)
    h = np.asarray(h, dtype=float)
    values = np.asarray(values, dtype=float)
    keep = np.isfinite(values) & np.isfinite(eps) & np.isfinite(h)
    eps, h, values = eps[keep], h[keep], values[keep]
    if values.size == 0:
        raise ValueError("no finite values to extrapolate")
    terms = list(terms)
    while True:
        if len(values) >= len(terms) + 1 + min_dof:
            coef, sigma, rms, full_rank = _lstsq(eps, h, values, terms)
            if full_rank:
                break
        if not terms:
            raise ValueError("cannot extrapolate: too few distinct points")
        terms.pop()
    spread = math.nan
    ratio = np.round(h / eps, 6)
    groups = [eps == e for e in np.unique(eps)] + [ratio == r for r in np.unique(ratio)]
    scale = float(np.linalg.norm(_weights(eps, h, terms)))
    for left_out in groups:
        rest = ~left_out
        if left_out.all() or not _well_posed(eps[rest], h[rest], terms, scale):
            continue
        c2, _, _, _ = _lstsq(eps[rest], h[rest], values[rest], terms)
        delta = abs(float(c2[0] - coef[0]))
        spread = delta if not np.isfinite(spread) else max(spread, delta)
    model = math.nan
    for extra in EXTENSIONS:
        more = terms + [extra]
        if extra in terms or len(values) < len(more) + 2 or not _well_posed(eps, h, more, scale):
            continue
        delta = abs(float(_lstsq(eps, h, values, more)[0][0] - coef[0]))
        model = delta if not np.isfinite(model) else max(model, delta)
    return Fit(tuple(terms), {t: float(c) for t, c in zip(terms, coef[1:])}, float(coef[0]),
               sigma, spread, int(values.size), rms, model)


# =========================================================================== corrections
def bulk_correction(problem, lambda_volume: float) -> float:
    """W of the exact-constraint state minus W of the same state in ``problem``'s box, from
    the far field: (1/32) lambda_V^2 eps^3 vol(box) / kappa (docs/sharp.md). In a box of
    volume vol the volume multiplier holds phi at -1 - lambda_V eps^3/(8 kappa) (and +1 -
    the same inside), which lowers W by this amount: a term that vanishes as eps -> 0 but is
    0.1% of e at eps = 0.03 on a 2 x 2 domain and grows with the box."""
    volume = float(problem.grid.weights.sum())
    return lambda_volume ** 2 * problem.eps ** 3 * volume / (32.0 * problem.kappa)


@dataclass(frozen=True)
class Corrected:
    """A state's reduced energy, raw and corrected (see ``corrected_energy``)."""

    e: float  # corrected: exact constraints, no far-field term
    raw: float  # W / ((2 sqrt 2/3) 8 pi kappa) as solved
    constraint: float  # (lambda_V (V - alpha) + lambda_S (S - beta)) in reduced units
    bulk: float  # bulk_correction in reduced units
    v: float  # phase-field reduced volume of V and S
    v_level_set: float
    lambda_volume: float
    lambda_area: float


def corrected_energy(problem, u) -> Corrected:
    """The reduced energy of ``u`` moved to what the sharp limit of (alpha, beta) sees.

    The penalised minimum has V = alpha + lambda_V/(2 M1), S = beta + lambda_S/(2 M2); it is
    the exact minimum for those V and S, so by the envelope theorem (dW/dalpha = -lambda_V,
    dW/dbeta = -lambda_S) W at the prescribed alpha, beta is W + lambda_V (V - alpha) +
    lambda_S (S - beta) to O(1/M^2). The far-field term ``bulk_correction`` is added back.
    """
    from vesicle.models.phasefield.diagnostics import diagnose, reduced_energy

    d = diagnose(problem, u)
    constraint = d.lambda_volume * d.volume_error + d.lambda_area * d.area_error
    bulk = bulk_correction(problem, d.lambda_volume)
    unit = reduced_energy(1.0, problem.kappa)
    return Corrected(d.reduced_energy + (constraint + bulk) * unit, d.reduced_energy,
                     constraint * unit, bulk * unit, d.reduced_volume,
                     d.level_set_reduced_volume, d.lambda_volume, d.lambda_area)


def target_reduced_volume(problem) -> float:
    """6 sqrt(pi) alpha / beta^1.5: the reduced volume the constraints prescribe, which the
    sharp limit of the exact-constraint state has (nan with the area free)."""
    from vesicle.models.phasefield.diagnostics import reduced_volume

    return reduced_volume(problem.alpha, problem.beta) if problem.m_area > 0 else math.nan


# ------------------------------------------------------------------ the predictor
FRONT_PHI = 0.999
"""The secant of ``Warm.predict`` moves the level where |phi| < this, phi itself elsewhere."""

# ========================================================================= the estimator
@dataclass(frozen=True)
class SharpDesign:
    """The solves of a per-point sharp limit and the fit through them.

    ``points``: (eps factor, h/eps) of each extra solve, the factor against the point's own
    eps; the point itself (its own eps and h, in its own box) is always the first value of
    the fit. ``terms``: the fit's terms (``TERMS``). ``error_terms``: the neglected terms
    whose largest coefficients on the references (``ERROR_COEFFICIENTS``) bound the model
    error (docs/sharp.md, 'Uncertainty'); ``alternatives``: other term sets whose e0 the
    uncertainty must also reach (a model check on the same values).
    """

    points: tuple[tuple[float, float], ...] = ((5.0 / 6.0, 0.5), (2.0 / 3.0, 0.5),
                                              (2.0 / 3.0, 0.4))
    terms: tuple[str, ...] = ("eps2", "r2", "h2")
    error_terms: tuple[str, ...] = ("r4", "r6", "eps4", "h2r2")
    alternatives: tuple[tuple[str, ...], ...] = ()
    margin: float = MARGIN
    use_point: bool = True  # the point's own value enters the fit


ERROR_COEFFICIENTS = {"r4": 0.037, "r6": 0.0092, "eps3": 35.0, "eps4": 1900.0, "h2r2": 1.8,
                      "h2": 12.0}
"""|coefficient| per unit of e0 of the terms a design may neglect: the largest of the joint
fits of the five references (benchmarks/sharp_reference.py; r4, r6, eps4, h2: the Clifford
torus; eps3: the gourd; h2r2 = eps^2 (h/eps)^4: the gourd)."""

DEFAULT_DESIGN = SharpDesign()
"""Three extra solves at eps' = 5/6 and 2/3 of the point's eps, on grids of h/eps = 1/2 and
0.4, and e0 + a eps^2 + b (h/eps)^2 + d h^2 through the four values (docs/sharp.md)."""

REFERENCE_DESIGN = SharpDesign(
    points=tuple((f, r) for f in (1.0, 5.0 / 6.0, 2.0 / 3.0, 0.5) for r in (0.5, 0.4, 1.0 / 3.0)),
    terms=("eps2", "eps4", "r2", "r4", "h2"), error_terms=(),
    alternatives=(("eps2", "eps3", "r2", "r4", "h2"),), use_point=False)
"""Twelve solves (eps 1, 5/6, 2/3 and 1/2 of the point's, each at h/eps = 1/2, 0.4 and 1/3;
the point's own value, at its coarse grid, is left out) for references along branches
(benchmarks/bench_sharp.py): within 2e-5 of the references of benchmarks/sharp_reference.py
(docs/sharp.md)."""


@dataclass(frozen=True)
class SharpSolve:
    """One solve of the fit (the point itself first)."""

    eps: float
    h: float
    grid: tuple[int, int]
    e: float  # corrected (corrected_energy)
    raw: float
    v: float  # phase-field reduced volume
    v_level_set: float
    newton: int
    seconds: float
    shape: str
    resolved: bool


@dataclass(frozen=True)
class Warm:
    """What one extra solve leaves for the next point's: its box, its state and multiplier at
    beta, and the state of the point before it on the same box (``older``, for the secant;
    None after a new box or a cold start)."""

    grid: object
    u: np.ndarray
    lam_area: float
    beta: float
    mirror_z: float
    older: tuple | None = None  # (u, beta) of the point before, on the same box

    def predict(self, beta: float) -> np.ndarray:
        """The state at ``beta``: a secant through the last two states in ``level`` (a moving
        interface is a shift of its level; a secant in phi smears a front that moves a
        fraction of eps per step), else the last state."""
        if self.older is None or self.older[1] == self.beta:
            return self.u
        u_old, beta_old = self.older
        step = (beta - self.beta) / (self.beta - beta_old)
        secant = self.u + step * (self.u - u_old)
        front = np.tanh(level(self.u) + step * (level(self.u) - level(u_old)))
        # in the bulk, where phi sits a little beyond +-1, atanh has no room: phi's secant
        near = (np.abs(self.u) < FRONT_PHI) | (np.abs(u_old) < FRONT_PHI)
        return np.where(near, front, secant)


@dataclass(frozen=True)
class SharpResult:
    """The sharp-interface estimate of one state (``SharpEstimator``)."""

    e: float  # sharp-limit reduced energy at v (nan: refused)
    e_error: float  # its uncertainty (docs/sharp.md)
    v: float  # sharp-limit reduced volume: the constraints' 6 sqrt(pi) alpha / beta^1.5
    v_error: float
    reason: str  # why refused ("" when e is given)
    solves: tuple[SharpSolve, ...] = ()
    fit: Fit | None = None
    seconds: float = 0.0
    newton_steps: int = 0
    warm: tuple = ()

    @property
    def ok(self) -> bool:
        return not self.reason

    # the names of the earlier SharpEstimate, for the trade study and old callers
    @property
    def e0(self) -> float:
        return self.e

    @property
    def points(self) -> list:
        return [(s.eps, s.h, s.e, True, s.shape) for s in self.solves]


def _refused(reason: str, start: float, solves=(), newton: int = 0, v=math.nan) -> SharpResult:
    log.warning("sharp limit: %s; no estimate", reason)
    return SharpResult(math.nan, math.nan, v, math.nan, reason, tuple(solves),
                       seconds=time.perf_counter() - start, newton_steps=newton)


LOOSE_BOX = 2.0
"""A previous point's box is kept while the body fits it with half the margin and has at most
this many margins of free space on every side: a body that shrank (a gourd shortening into a
ball near the sphere) gets a fitted box again. On a box fitted to the gourd of beta 6.5 the
extra solves of the near-spherical gourd at beta 5.25 missed their volume by 7e-5 in v and
the estimate was 1.7% high (benchmarks/bench_sharp_bridge.py; docs/sharp-model.md)."""

EXTRA_DT = 1e-2
"""First flow step of the extra solves (the scene's is for seeds): they start near an
equilibrium, and when plain Newton stalls a flow from dt = 1e-4 doubles a dozen times first."""


def _extra_settings(solver):
    dt = min(max(solver.dt_initial, EXTRA_DT), solver.dt_max)
    return dataclasses.replace(solver, dt_initial=dt)


class SharpEstimator:
    """Per-point sharp-interface estimates along a branch (docs/sharp.md, 'Per point').

    ``estimator(scene, problem, u, lam_area, previous)`` relaxes the state ``u`` of
    ``problem`` (area multiplier ``lam_area``, ``SolveResult.area_multiplier``) at the extra
    (eps, h) of ``design``, on boxes fitted to the body, and fits the corrected energies. It
    refuses (``SharpResult.reason``) when the state or a solve is under-resolved
    (``classify.resolution``), a solve fails or does not converge, or the topology changes.
    ``previous``: the estimate of the point before on the same branch; its solves warm-start
    these (on the same boxes while the body fits them). The estimator keeps one linear
    solver per design point, so that PARDISO's analysis is reused while a box stays.
    """

    def __init__(self, design: SharpDesign = DEFAULT_DESIGN, settings=None):
        self.design = design
        self.settings = settings  # SolverSettings of the extra solves (default: the scene's)
        self._factorizers: dict = {}  # design point -> linear.Factorizer

    def __call__(self, scene, problem, u, lam_area: float,
                 previous: SharpResult | None = None) -> SharpResult:
        from vesicle.models.phasefield.grid import unfold
        from vesicle.shapes.classify import classify

        start = time.perf_counter()
        settings = self.settings or _extra_settings(scene.solver)
        u = np.asarray(u, dtype=np.float64).reshape(problem.grid.shape)
        v0 = target_reduced_volume(problem)
        base = classify(*unfold(problem.grid, u), eps=problem.eps)
        if not base.resolution.resolved:
            return _refused(base.resolution.message(), start, v=v0)
        own = corrected_energy(problem, u)
        solves = [SharpSolve(problem.eps, problem.grid.h, problem.grid.shape, own.e, own.raw,
                             own.v, own.v_level_set, 0, 0.0, base.name, True)]
        warm, newton = [], 0
        for k, (factor, ratio) in enumerate(self.design.points):
            eps = problem.eps * factor
            before = None if previous is None or len(previous.warm) <= k else previous.warm[k]
            try:
                solve, state, shape = self._solve(k, problem, u, lam_area, eps, ratio * eps,
                                                  before, settings)
            except SolverError as exc:
                return _refused(f"solver failed at eps {eps:.4g}: {exc}", start, solves,
                                newton, v0)
            solves.append(solve)
            newton += solve.newton
            if state is None:
                return _refused(f"no convergence at eps {eps:.4g}, h {ratio * eps:.4g}", start,
                                solves, newton, v0)
            warm.append(state)
            if shape.topology != base.topology:
                return _refused(f"the topology changed ({base.name} -> {shape.name}) at eps "
                                f"{eps:.4g}, h {ratio * eps:.4g}", start, solves, newton, v0)
            if not shape.resolution.resolved:
                return _refused(shape.resolution.message(), start, solves, newton, v0)
        fit, error = self._fit(solves)
        v, v_error = v0, 0.0
        if not math.isfinite(v0):  # the area is free: the volume the fit's states reach
            used = solves if self.design.use_point else solves[1:]
            values = np.array([s.v for s in used])
            v = float(np.linalg.pinv(_design(np.array([s.eps for s in used]),
                                             np.array([s.h for s in used]), fit.terms))[0]
                      @ values)
            v_error = float(np.abs(values - v).max())
        return SharpResult(fit.e0, error, v, v_error, "", tuple(solves), fit,
                           time.perf_counter() - start, newton, tuple(warm))

    # ------------------------------------------------------------------------- one solve
    def _grid(self, problem, u, eps, h, before: Warm | None):
        """The previous point's box for this design point while the body still fits it with
        half the margin and not more than LOOSE_BOX margins (so that its state warm-starts
        this one), else a new fitted box.
        Returns (grid, z of its mirror plane or pinned centroid, whether it is the old one)."""
        if before is not None and math.isclose(before.grid.h, h, rel_tol=1e-12):
            extent = zero_extent(problem.grid, u)
            grid, pad = before.grid, 0.5 * self.design.margin * eps
            if extent is not None:
                r_top, z_low, z_high = extent
                centre = 0.0 if problem.grid.mirror else centroid(problem.grid, u)
                loose = LOOSE_BOX * self.design.margin * eps  # more free space: refit
                if grid.mirror:
                    reach = max(z_high - centre, centre - z_low)
                    fits = (r_top + pad <= grid.r_max and reach + pad <= grid.z_length
                            and abs(centre - before.mirror_z) < 0.5 * h)
                    snug = r_top + loose >= grid.r_max and reach + loose >= grid.z_length
                else:
                    fits = (r_top + pad <= grid.r_max and z_low - pad >= grid.z[0]
                            and z_high + pad <= grid.z[-1])
                    snug = (r_top + loose >= grid.r_max and z_low - loose <= grid.z[0]
                            and z_high + loose >= grid.z[-1])
                if fits and snug:
                    return grid, before.mirror_z, True
        grid, centre = fitted_grid(problem, u, eps, h, self.design.margin)
        return grid, centre, False

    def _solve(self, k, problem, u, lam_area, eps, h, before, settings):
        """Relax (alpha, beta) at (eps, h) from ``u``: (SharpSolve, Warm or None if it did not
        converge, its ShapeClass). Warm-started from the previous point's solve (``Warm``),
        else (and if that fails) from ``u`` moved to the box (``transfer``)."""
        from vesicle.models.phasefield.grid import unfold
        from vesicle.models.phasefield.linear import Factorizer
        from vesicle.models.phasefield.solver import relax
        from vesicle.shapes.classify import classify

        start = time.perf_counter()
        grid, centre, reused = self._grid(problem, u, eps, h, before)
        pin = 0.0 if grid.mirror else (problem.m_centre or problem.m_volume)
        sub = dataclasses.replace(problem, grid=grid, eps=eps, m_centre=pin, z_centre=centre)
        if k not in self._factorizers:
            self._factorizers[k] = Factorizer(settings.linear_solver)
        factorizer = self._factorizers[k]
        guesses = []
        if before is not None and math.isclose(before.grid.h, h, rel_tol=1e-12):
            predicted = before.predict(problem.beta)
            if not reused:  # the body outgrew the old box: carry the prediction over
                predicted = transfer(dataclasses.replace(sub, grid=before.grid), predicted,
                                     grid, eps)
            guesses.append((predicted, before.lam_area))
        guesses.append((None, lam_area))
        newton = 0
        for guess, lam in guesses:
            guess = transfer(problem, u, grid, eps) if guess is None else guess
            result = relax(sub, guess, settings, newton_first=True, lam_area=lam,
                           factorizer=factorizer)
            newton += result.newton_steps
            if result.converged:
                break
        shape = classify(*unfold(grid, result.u), eps=eps)
        found = corrected_energy(sub, result.u)
        solve = SharpSolve(eps, h, grid.shape, found.e, found.raw, found.v, found.v_level_set,
                           newton, time.perf_counter() - start, shape.name,
                           shape.resolution.resolved)
        if not result.converged:
            return solve, None, shape
        older = (before.u, before.beta) if reused else None
        return solve, Warm(grid, result.u, result.area_multiplier, problem.beta, centre,
                           older), shape

    # --------------------------------------------------------------------------- the fit
    def _fit(self, solves) -> tuple[Fit, float]:
        """The design's fit through the corrected energies and its uncertainty: the model
        error bound (``model_error``), the grid-phase noise of each value amplified by its
        weight in e0, the fit's own (leave-one-level-out) uncertainty and the change of e0
        under the ``alternatives``, added in quadrature."""
        used = solves if self.design.use_point else solves[1:]
        eps = np.array([s.eps for s in used])
        h = np.array([s.h for s in used])
        values = np.array([s.e for s in used])
        fit = extrapolate(eps, h, values, self.design.terms)
        weights = np.linalg.pinv(_design(eps, h, fit.terms))[0]
        scale = abs(fit.e0)
        parts = [model_error(weights, eps, h, self.design.error_terms) * scale,
                 float(np.sqrt(np.sum((weights * grid_phase_noise(h / eps)) ** 2))) * scale]
        if np.isfinite(fit.uncertainty):
            parts.append(fit.uncertainty)
        for terms in self.design.alternatives:
            parts.append(abs(extrapolate(eps, h, values, terms).e0 - fit.e0))
        return fit, float(math.sqrt(sum(p * p for p in parts)))


def model_error(weights, eps, h, terms) -> float:
    """|change of e0| (per unit of e0) that the neglected ``terms`` can cause, each at its bound
    ``ERROR_COEFFICIENTS``, in quadrature: sqrt(sum over terms of (C_t sum_i w_i t(eps_i,
    h_i))^2), with w the fit's weights of e0."""
    return float(math.sqrt(sum((ERROR_COEFFICIENTS[t] * (weights @ TERMS[t](eps, h))) ** 2
                               for t in terms)))


def grid_phase_noise(ratio) -> np.ndarray:
    """Relative scatter of e at h/eps = ``ratio`` that no smooth term follows: where the
    interface sits between nodes changes e by about 1e-4 at h/eps = 2/3 and ten times less at
    h/eps = 1/2 (benchmarks/sharp_reference.py, docs/sharp.md)."""
    ratio = np.asarray(ratio, dtype=float)
    return 0.1 * np.exp(-4.6 / ratio)


def sharp_limit(scene, problem, u, lam_area, factorizer=None, *, design=DEFAULT_DESIGN,
                details: bool = False, previous: SharpResult | None = None):
    """The sharp-interface reduced energy of the converged state ``u`` (``SharpEstimator``):
    a float (nan when refused, with a warning logged), or with ``details`` the
    ``SharpResult``. ``factorizer`` is accepted for the callers of the former interface."""
    result = SharpEstimator(design)(scene, problem, u, lam_area, previous)
    return result if details else result.e
