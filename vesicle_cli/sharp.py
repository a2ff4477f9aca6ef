"""The sharp-interface limit: extrapolation of e(eps, h) to eps, h -> 0 (docs/trade.md).

``extrapolate`` fits values measured at several interface widths eps and meshes h to
e0 + a linear combination of the terms of ``TERMS`` and returns e0 with its uncertainty;
``vesicle trade`` uses it for the references of its scenes. ``sharp_limit`` does the same
for one converged state with three extra warm-started solves at nearby (eps, h): what
``vesicle continue`` records per point when ``continuation.sharp_limit`` is on.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from .errors import SolverError

log = logging.getLogger(__name__)


# ========================================================================= extrapolation
TERMS = {
    "eps": lambda eps, h: eps,
    "eps2": lambda eps, h: eps ** 2,
    "eps3": lambda eps, h: eps ** 3,
    "r2": lambda eps, h: (h / eps) ** 2,
    "r4": lambda eps, h: (h / eps) ** 4,
    "h2": lambda eps, h: h ** 2,
}
"""Basis functions of the fit; r = h/eps (docs/trade.md, 'The fit')."""


@dataclass
class Fit:
    """A least-squares fit value(eps, h) = e0 + sum_k c_k term_k(eps, h)."""

    terms: tuple[str, ...]
    coefficients: dict
    e0: float
    sigma: float  # standard error of e0 from the residuals (nan without a spare point)
    spread: float  # |e0 - e0 of the same fit without the coarsest grid level| (nan: none)
    points: int
    rms: float

    @property
    def uncertainty(self) -> float:
        """sigma and spread combined (either may be nan)."""
        parts = [x for x in (self.sigma, self.spread) if np.isfinite(x)]
        return float(math.sqrt(sum(x * x for x in parts))) if parts else math.nan

    def predict(self, eps, h):
        eps, h = np.asarray(eps, float), np.asarray(h, float)
        out = np.full(np.broadcast(eps, h).shape, self.e0)
        for name in self.terms:
            out = out + self.coefficients[name] * TERMS[name](eps, h)
        return out

    def as_dict(self) -> dict:
        return {"terms": list(self.terms), "coefficients": self.coefficients, "e0": self.e0,
                "sigma": self.sigma, "spread": self.spread, "uncertainty": self.uncertainty,
                "points": self.points, "rms": self.rms}


def _lstsq(eps, h, values, terms):
    columns = [np.ones_like(eps)] + [TERMS[t](eps, h) for t in terms]
    a = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(a, values, rcond=None)
    resid = values - a @ coef
    dof = len(values) - len(columns)
    sigma = math.nan
    rms = math.nan
    if dof > 0:
        s2 = float(resid @ resid) / dof
        rms = math.sqrt(s2)
        cov = s2 * np.linalg.pinv(a.T @ a)
        sigma = float(math.sqrt(max(cov[0, 0], 0.0)))
    elif dof == 0:
        rms = 0.0
    return coef, sigma, rms, np.linalg.matrix_rank(a) == len(columns)


def extrapolate(eps, h, values, terms=("eps2",), min_dof: int = 0) -> Fit:
    """Fit ``values`` at (eps, h) to e0 + sum of ``terms`` and return e0 (eps, h -> 0).

    Terms are dropped from the end of the list until the fit has ``min_dof`` spare
    points and a full-rank design. ``sigma`` is the least-squares standard error of e0,
    ``spread`` the largest change of e0 when the largest eps, the smallest eps or the
    coarsest h/eps is left out (a check that the points are asymptotic).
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
    # The model error: how far e0 moves when the largest or the smallest eps, or the
    # coarsest grid, is left out (only where the rest still determines every term).
    spread = math.nan
    ratio = np.round(h / eps, 6)
    subsets = [eps < eps.max(), eps > eps.min(), ratio < ratio.max()]
    n_terms = len(terms) + 1
    for keep in subsets:
        if keep.all() or keep.sum() < n_terms + 1:
            continue
        design = np.column_stack([np.ones(int(keep.sum()))]
                                 + [TERMS[t](eps[keep], h[keep]) for t in terms])
        if np.linalg.cond(design / np.linalg.norm(design, axis=0)) > 1e8:
            continue
        c2, _, _, ok = _lstsq(eps[keep], h[keep], values[keep], terms)
        if ok:
            delta = abs(float(c2[0] - coef[0]))
            spread = delta if not np.isfinite(spread) else max(spread, delta)
    return Fit(tuple(terms), {t: float(c) for t, c in zip(terms, coef[1:])}, float(coef[0]),
               sigma, spread, int(values.size), rms)


# =========================================================================== sharp limit
SHARP_DESIGN = ((1.0, 0.75), (1.25, 1.25), (1.25, 1.5))
"""(eps factor, h factor) of the extra solves of ``sharp_limit``, besides the point itself."""
SHARP_TERMS = ("eps2", "r2", "h2")


def _regrid(problem, u, eps_new: float, h_new: float):
    """The body of ``u`` on a grid of mesh ``h_new``, with its profile widened to ``eps_new``.

    The free space between the body and the open sides is scaled with eps, so that the
    effect of the box (a function of that space over eps) is the same at each eps of the
    fit. phi is interpolated (RegularGridInterpolator on the mirrored field, as for a file
    seed), then its tanh profile rescaled: tanh(atanh(phi) eps / eps_new).
    """
    from scipy.interpolate import RegularGridInterpolator

    from .diagnostics import mirrored_field
    from .domain import body_extent
    from .grid import Grid

    grid = problem.grid
    u = np.asarray(u).reshape(grid.shape)
    extent = body_extent(grid, u)
    grow = eps_new / problem.eps
    if extent is None:
        r_top, z_low, z_high = 0.0, grid.z[0], grid.z[-1]
    else:
        r_top, z_low, z_high = extent
    r_max = r_top + grow * (grid.r_max - r_top)
    z_top = z_high + grow * (grid.z[-1] - z_high)
    z_bottom = grid.z[0] if grid.mirror else z_low - grow * (z_low - grid.z[0])
    m = max(4, math.ceil(r_max / h_new - 1e-9))
    n = max(4, math.ceil((z_top - z_bottom) / h_new - 1e-9))
    if grid.quadrature == "simpson":
        n += n % 2
        if grid.variant == "node":
            m += m % 2
    new = Grid(m=m, n=n, h=h_new, variant=grid.variant, quadrature=grid.quadrature,
               z_origin=z_bottom, mirror=grid.mirror)
    r, z, phi = mirrored_field(grid, u)
    interpolate = RegularGridInterpolator((r, z), phi, bounds_error=False, fill_value=-1.0)
    rr, zz = new.mesh()
    v = interpolate(np.column_stack([rr.ravel(), zz.ravel()])).reshape(new.shape)
    v = np.tanh(np.arctanh(np.clip(v, -1.0 + 1e-12, 1.0 - 1e-12)) * problem.eps / eps_new)
    return new, v


@dataclass
class SharpEstimate:
    """What ``sharp_limit`` computed (``sharp_limit(..., details=True)``)."""

    e0: float
    points: list  # (eps, h, e, converged, shape)
    fit: Fit | None
    seconds: float
    newton_steps: int
    reason: str = ""


def _topology(shape) -> tuple[int, int, int]:
    return shape.components, shape.genus, shape.cavities


def sharp_limit(scene, problem, u, lam_area, factorizer=None, *, design=SHARP_DESIGN,
                terms=SHARP_TERMS, details: bool = False):
    """The sharp-interface (eps -> 0) reduced energy of the converged state ``u``.

    ``problem`` is the problem ``u`` solves (its grid may be a fitted box), ``lam_area``
    its area multiplier (``SolveResult.area_multiplier``). The same volume and area are
    relaxed at the (eps, h) of ``design`` (factors of the point's own eps and h), each
    warm-started from ``u`` regridded and its profile widened, and e(eps, h) of the four
    states is fitted by ``extrapolate`` to e0 + a eps^2 + b (h/eps)^2 + d h^2: both eps
    and h must vary, since at h/eps = 0.5 the grid error is as large as the eps error.
    ``factorizer`` is used for solves on ``problem``'s own grid (none in the default
    design). Returns nan (and logs a warning) when an extra solve fails, does not
    converge, or changes the topology (components, genus, cavities): the extrapolation
    would mix branches. A change of name alone (pancake <-> dimpled-disc, a threshold on
    the dimple depth) is the same branch and is kept.
    With ``details`` returns a ``SharpEstimate``.
    """
    from .classify import classify
    from .diagnostics import reduced_energy
    from .grid import unfold
    from .linear import Factorizer
    from .solver import relax

    start = time.perf_counter()
    u = np.asarray(u).reshape(problem.grid.shape)
    base = classify(*unfold(problem.grid, u))
    base_class, base_topology = base.name, _topology(base)
    e_base = reduced_energy(problem.parts(u).bending, problem.kappa)
    points = [(problem.eps, problem.grid.h, e_base, True, base_class)]
    newton = 0
    reason = ""
    for eps_f, h_f in design:
        eps_new, h_new = problem.eps * eps_f, problem.grid.h * h_f
        if eps_f == 1.0 and h_f == 1.0:
            continue
        grid, v = _regrid(problem, u, eps_new, h_new)
        sub = dataclasses.replace(problem, grid=grid, eps=eps_new)
        same_grid = grid == problem.grid
        fac = factorizer if (same_grid and factorizer is not None) else \
            Factorizer(scene.solver.linear_solver)
        try:
            result = relax(sub, v, scene.solver, newton_first=True, lam_area=lam_area,
                           factorizer=fac)
        except SolverError as exc:
            reason = f"solver failed at eps {eps_new:.4g}, h {h_new:.4g}: {exc}"
            points.append((eps_new, h_new, math.nan, False, ""))
            break
        newton += result.newton_steps
        found = classify(*unfold(grid, result.u))
        shape = found.name
        e = reduced_energy(sub.parts(result.u).bending, problem.kappa)
        points.append((eps_new, h_new, e, result.converged, shape))
        if not result.converged:
            reason = f"no convergence at eps {eps_new:.4g}, h {h_new:.4g} ({result.reason})"
            break
        if _topology(found) != base_topology:
            reason = (f"the topology changed ({base_class} -> {shape}) at eps {eps_new:.4g}, "
                      f"h {h_new:.4g}")
            break
    fit = None
    e0 = math.nan
    if not reason:
        arr = np.array([(p[0], p[1], p[2]) for p in points])
        fit = extrapolate(arr[:, 0], arr[:, 1], arr[:, 2], terms)
        e0 = fit.e0
    else:
        log.warning("sharp limit: %s; no estimate", reason)
    seconds = time.perf_counter() - start
    if details:
        return SharpEstimate(e0, points, fit, seconds, newton, reason)
    return e0
