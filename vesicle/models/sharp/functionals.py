"""Energy, area, volume and closure of the meridian, with exact gradients and Hessians.

Every functional here is a Gauss sum F = sum_j w_j g(q_j, p_j, rho_j, L) of a pointwise integrand
g of four fields at the nodes: p = psi, q = dpsi/du, rho = r / L and the length L. Only rho is
non-local: rho = R cos p with R the running integral minus its drift,

    rho(u) = int_0^u cos psi - u int_0^1 cos psi,

which is r / L wherever the meridian closes (int_0^1 cos psi = 0, a constraint) and keeps
rho(1) = 0 off it, so that sin psi / rho stays finite at the upper pole during Newton steps.
``reduce`` applies the chain rule through these maps once, for any integrand given with its
partial derivatives (``Local``), so that each functional is its few lines of calculus
(docs/sharp-model.md, "Discretisation", derivatives).

The fields are linear in the unknowns x = (a, L) except through cos p and sin p:
dp/da = values, dq/da = slopes, drho/da = R diag(-sin p) values. A closed meridian off the
axis (genus 1) adds rho0 = r(0) / L to rho (and to a, with zero columns in values and slopes).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vesicle.models.sharp.discretisation import Discretisation

FIELDS = ("q", "p", "r", "L")
PAIRS = tuple((a, b) for i, a in enumerate(FIELDS) for b in FIELDS[i:])


@dataclasses.dataclass(frozen=True)
class Kinematics:
    """The fields at the nodes for one x = (a, L), and their derivatives in a (shared by all)."""

    disc: Discretisation
    length: float
    p: np.ndarray
    q: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    rho: np.ndarray
    rho_map: np.ndarray  # R: rho = R cos p
    dp: np.ndarray  # dp/da (nodes x modes)
    dq: np.ndarray  # dq/da
    drho: np.ndarray  # drho/da

    @classmethod
    def of(cls, disc: Discretisation, x: np.ndarray) -> Kinematics:
        a, length = x[:-1], float(x[-1])
        p, q = disc.angle(a)
        cos, sin = np.cos(p), np.sin(p)
        rho_map = disc.closing
        drho = (rho_map * -sin[None, :]) @ disc.values
        rho = rho_map @ cos
        if disc.radius is not None:  # genus 1: rho = rho0 + R cos p, the curve off the axis
            rho = rho + a[disc.radius]
            drho[:, disc.radius] = 1.0
        return cls(disc, length, p, q, cos, sin, rho, rho_map, disc.values, disc.slopes, drho)


@dataclasses.dataclass
class Local:
    """An integrand's value and partial derivatives at the nodes, by field names ("q", "p", "r",
    "L"); first partials in ``d1[name]``, second in ``d2[(name, name)]`` (FIELDS order). A missing
    entry is zero. Locals add and scale, so a Lagrangian is combined before one reduction."""

    value: np.ndarray
    d1: dict
    d2: dict

    def __add__(self, other: Local) -> Local:
        return Local(self.value + other.value, _merge(self.d1, other.d1), _merge(self.d2, other.d2))

    def scaled(self, factor: float) -> Local:
        return Local(factor * self.value, {k: factor * v for k, v in self.d1.items()},
                     {k: factor * v for k, v in self.d2.items()})


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for key, value in b.items():
        out[key] = out[key] + value if key in out else value
    return out


def bending(k: Kinematics, c0: float) -> Local:
    """e = W / 8 pi kappa = (1/8) int (H - c0)^2 r ds; with H = (q + sin p / rho) / L and
    r ds = L^2 rho du: g = h^2 rho / 8, h = q + sin p / rho - c0 L."""
    q, cos, sin, rho, c = k.q, k.cos, k.sin, k.rho, c0
    h = q + sin / rho - c * k.length
    return Local(h * h * rho / 8.0,
                 {"q": h * rho / 4.0, "p": h * cos / 4.0, "r": (h * h - 2.0 * h * sin / rho) / 8.0,
                  "L": -c * h * rho / 4.0},
                 {("q", "q"): rho / 4.0, ("q", "p"): cos / 4.0, ("q", "r"): (h - sin / rho) / 4.0,
                  ("q", "L"): -c * rho / 4.0,
                  ("p", "p"): (cos * cos / rho - h * sin) / 4.0, ("p", "r"): -sin * cos / (4.0 * rho * rho),
                  ("p", "L"): -c * cos / 4.0,
                  ("r", "r"): sin * sin / (4.0 * rho ** 3), ("r", "L"): -c * (q - c * k.length) / 4.0,
                  ("L", "L"): c * c * rho / 4.0})


def bending_c0(k: Kinematics, c0: float) -> Local:
    """d g / d c0 of ``bending`` (first partials only): what continuation in c0 needs."""
    q, cos, sin, rho, length = k.q, k.cos, k.sin, k.rho, k.length
    h = q + sin / rho - c0 * length
    return Local(-length * h * rho / 4.0,
                 {"q": -length * rho / 4.0, "p": -length * cos / 4.0,
                  "r": -length * (q - c0 * length) / 4.0, "L": -rho * (h - c0 * length) / 4.0}, {})


def mean_curvature_integral(k: Kinematics) -> Local:
    """M = int H dA = 2 pi L int (q rho + sin p) du (the sphere of radius 1: 8 pi): the area
    difference of the bilayer's leaflets is D M, D their distance (the ADE term)."""
    q, rho, sin, cos, length = k.q, k.rho, k.sin, k.cos, k.length
    two_pi = 2.0 * math.pi
    return Local(two_pi * length * (q * rho + sin),
                 {"q": two_pi * length * rho, "p": two_pi * length * cos, "r": two_pi * length * q,
                  "L": two_pi * (q * rho + sin)},
                 {("q", "r"): two_pi * length * np.ones_like(q), ("q", "L"): two_pi * rho,
                  ("p", "p"): -two_pi * length * sin, ("p", "L"): two_pi * cos, ("r", "L"): two_pi * q})


def area(k: Kinematics) -> Local:
    """A = 2 pi int r ds = 2 pi L^2 int rho du."""
    length, rho = k.length, k.rho
    one = np.ones_like(rho)
    return Local(2.0 * math.pi * length ** 2 * rho,
                 {"r": 2.0 * math.pi * length ** 2 * one, "L": 4.0 * math.pi * length * rho},
                 {("r", "L"): 4.0 * math.pi * length * one, ("L", "L"): 4.0 * math.pi * rho})


def volume(k: Kinematics) -> Local:
    """V = pi int r^2 dz = pi L^3 int rho^2 sin p du."""
    length, rho, sin, cos = k.length, k.rho, k.sin, k.cos
    pi = math.pi
    return Local(pi * length ** 3 * rho ** 2 * sin,
                 {"p": pi * length ** 3 * rho ** 2 * cos, "r": 2 * pi * length ** 3 * rho * sin,
                  "L": 3 * pi * length ** 2 * rho ** 2 * sin},
                 {("p", "p"): -pi * length ** 3 * rho ** 2 * sin, ("p", "r"): 2 * pi * length ** 3 * rho * cos,
                  ("p", "L"): 3 * pi * length ** 2 * rho ** 2 * cos, ("r", "r"): 2 * pi * length ** 3 * sin,
                  ("r", "L"): 6 * pi * length ** 2 * rho * sin, ("L", "L"): 6 * pi * length * rho ** 2 * sin})


def closure(k: Kinematics) -> Local:
    """int_0^1 cos psi du: r(1) / L, zero for a closed meridian."""
    return Local(k.cos.copy(), {"p": -k.sin}, {("p", "p"): -k.cos})


def closure_z(k: Kinematics) -> Local:
    """int_0^1 sin psi du: (z(1) - z(0)) / L, zero for a meridian closed round (genus 1)."""
    return Local(k.sin.copy(), {"p": k.cos}, {("p", "p"): -k.sin})


def reduce(k: Kinematics, local: Local, hessian: bool = True):
    """F, dF/dx and (if ``hessian``) d2F/dx2 for x = (a, L), by the chain rule through the fields.

    The only second derivative of a field in x is that of rho in p (d2 rho_j / dp_m^2 =
    -R_jm cos p_m), which gives the diagonal term ``curl`` below.
    """
    w = k.disc.weights
    da = {"q": k.dq, "p": k.dp, "r": k.drho}
    weighted = {name: w * value for name, value in local.d1.items()}
    n = k.dp.shape[1]
    grad = np.zeros(n + 1)
    for name, value in weighted.items():
        if name == "L":
            grad[n] = value.sum()
        else:
            grad[:n] += da[name].T @ value
    total = float(w @ local.value)
    if not hessian:
        return total, grad
    hess = np.zeros((n + 1, n + 1))
    if "r" in weighted:
        curl = -k.cos * (k.rho_map.T @ weighted["r"])
        hess[:n, :n] += (k.dp.T * curl) @ k.dp
    # sum over field pairs of A_f^T diag(w d2_fg) A_g, gathered per f first: one product
    # (modes x nodes x modes) per field instead of one per pair
    gathered: dict = {}
    for (f, g), value in local.d2.items():
        wv = w * value
        if f == "L" and g == "L":
            hess[n, n] += wv.sum()
        elif g == "L":
            hess[:n, n] += da[f].T @ wv
        else:
            _gather(gathered, f, wv[:, None] * da[g])
            if f != g:
                _gather(gathered, g, wv[:, None] * da[f])
    pairs = np.zeros((n, n))
    for f, columns in gathered.items():
        pairs += da[f].T @ columns
    # symmetric to the last bit, as the pairwise sum was: the inertia and the null vectors at
    # a branch point (where K is singular) see a round-off asymmetry
    hess[:n, :n] += 0.5 * (pairs + pairs.T)
    hess[n, :n] = hess[:n, n]
    return total, grad, hess


def _gather(gathered: dict, name: str, columns: np.ndarray) -> None:
    if name in gathered:
        gathered[name] += columns
    else:
        gathered[name] = columns
