"""The bridge from 2D: an axisymmetric state phi(r, z) of the (r, z) model on the Cartesian
grid, optionally pushed along an azimuthal eigenmode psi(r, z) cos(m theta) (docs/full-3d.md,
section 8).

The field is interpolated by a bicubic spline of the (r, z) nodes, extended the way the
axisymmetric model's ghosts extend it: folded about the axis (phi(-r) = phi(r)), -1 beyond
r_max and beyond the z ends (a mirrored grid is reflected about its plane first). The 3D box
takes the axisymmetric grid's spacing unless told otherwise, its extent (r_max across, the z
range along the axis) plus two node layers of walls held at phi = -1, and the symmetry the state has:

* x and y are mirror axes (the eighth or quarter box) unless an odd m is pushed:
  cos(m theta) is even in y for every m, but in x only for even m, so an odd m makes x periodic;
* z is a mirror axis about the body's centroid when the state is symmetric there (always for
  a mirrored axisymmetric grid), periodic over the grid's z range otherwise; asking for a
  mirror that the state breaks is refused naming ``bridge.z_symmetry``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RectBivariateSpline

from vesicle.errors import ConfigError
from vesicle.models.cartesian.grid import CartesianGrid
from vesicle.models.cartesian.model import CartesianModel

Z_SYMMETRIES = ("auto", "mirror", "periodic")
SYMMETRY_TOLERANCE = 1e-3
"""max |phi(zc + t) - phi(zc - t)| below which a state counts as symmetric about z = zc."""
WALLS = 2
"""Node layers beyond the axisymmetric domain in the box; the nodes outside that domain are
held at phi = -1 (CartesianModel.region), the axisymmetric model's Dirichlet walls. A free
mirror or periodic face would let the bulk outside shift off -1 under the volume multiplier
and store volume (docs/full-3d.md, section 8)."""
PAD = 4
"""Nodes of phi = -1 added beyond r_max and the z ends before the spline is fitted."""


@dataclass(frozen=True)
class Embedded:
    """An axisymmetric state on the Cartesian grid."""

    model: CartesianModel
    x: np.ndarray  # the field, flat
    z_centre: float  # the axisymmetric z that 3D z = 0 is
    m: int | None  # the pushed sector (None: none)
    amplitude: float


def _extended(grid2d, values: np.ndarray, fill: float = -1.0, parity: int = 1):
    """(r, z, values) extended by the axis fold (values(-r) = parity values(r): -1 for the
    psi of an odd sector m), the mirror plane and PAD ghost nodes."""
    h = grid2d.h
    r, z = np.asarray(grid2d.r), np.asarray(grid2d.z)
    if grid2d.mirror:  # reflect about the plane z = z_origin (node j = 0 lies on it)
        z = np.concatenate([2 * z[0] - z[:0:-1], z])
        values = np.concatenate([values[:, :0:-1], values], axis=1)
    r = np.concatenate([-r[::-1], r, r[-1] + h * np.arange(1, PAD + 1)])
    values = np.concatenate([parity * values[::-1], values, np.full((PAD, values.shape[1]), fill)], axis=0)
    z = np.concatenate([z[0] - h * np.arange(PAD, 0, -1), z, z[-1] + h * np.arange(1, PAD + 1)])
    pad = np.full((values.shape[0], PAD), fill)
    return r, z, np.concatenate([pad, values, pad], axis=1)


def _spline(grid2d, values: np.ndarray, fill: float, parity: int = 1):
    """The bicubic spline of the extended field, the largest r and the z range it covers."""
    r, z, v = _extended(grid2d, values, fill, parity)
    return RectBivariateSpline(r, z, v, kx=3, ky=3), float(r[-1]), (float(z[0]), float(z[-1]))


def sample(grid2d, values: np.ndarray, grid: CartesianGrid, z_centre: float, fill: float = -1.0,
           parity: int = 1) -> np.ndarray:
    """values(r, z) (an (r, z) grid field) at the Cartesian nodes, 3D z = axisymmetric z - z_centre."""
    values = np.asarray(values, dtype=np.float64).reshape(grid2d.shape)
    spline, r_end, (z_low, z_high) = _spline(grid2d, values, fill, parity)
    x, y, z = grid.coordinates()
    rho = np.broadcast_to(np.sqrt(x**2 + y**2), grid.shape)
    zz = np.broadcast_to(z + z_centre, grid.shape)
    out = spline.ev(rho.ravel(), zz.ravel()).reshape(grid.shape)
    outside = (rho >= r_end) | (zz <= z_low) | (zz >= z_high)
    out[outside] = fill
    return out


def body_centre_z(grid2d, u: np.ndarray) -> float:
    """The z of the body's centroid (the mirror plane of a mirrored grid)."""
    if grid2d.mirror:
        return float(grid2d.z[0])
    mass = np.asarray(grid2d.weights) * (1.0 + u)
    return float(np.sum(mass * np.asarray(grid2d.z)[None, :]) / np.sum(mass))


def _symmetric_about(grid2d, u: np.ndarray, z_centre: float) -> float:
    """max |phi(r, zc + t) - phi(r, zc - t)| over the grid's nodes (by the spline)."""
    spline, _, _ = _spline(grid2d, u, -1.0)
    t = np.asarray(grid2d.z) - z_centre
    r = np.asarray(grid2d.r)
    return float(np.max(np.abs(spline(r, z_centre + t) - spline(r, z_centre - t[::-1])[:, ::-1])))


def cropped_domain(grid2d, u: np.ndarray, margin: float | None) -> tuple[float, float, float]:
    """(rho_max, z_low, z_high) of the part of the axisymmetric domain the box holds: all of it
    (a mirrored grid reflected about its plane), or with ``margin`` the body's extent (phi above
    domain.BODY_LEVEL) grown by ``margin`` on every side, within the domain."""
    low = 2 * grid2d.z[0] - grid2d.z[-1] if grid2d.mirror else float(grid2d.z[0])
    whole = (float(grid2d.r_max), float(low), float(grid2d.z[-1]))
    if margin is None:
        return whole
    if not margin > 0.0:
        raise ConfigError(f"bridge.margin must be positive, got {margin!r}")
    from vesicle.models.phasefield.domain import body_extent

    extent = body_extent(grid2d, u)
    if extent is None:
        return whole
    r_top, z_low, z_high = extent
    if grid2d.mirror:  # the body's reflection too
        z_low = 2 * grid2d.z[0] - z_high
    return (min(whole[0], r_top + margin), max(whole[1], z_low - margin), min(whole[2], z_high + margin))


def box_for(grid2d, u: np.ndarray, *, h: float | None = None, m: int | None = None,
            z_symmetry: str = "auto", workers: int = 1,
            margin: float | None = None) -> tuple[CartesianGrid, float]:
    """The Cartesian grid that holds the axisymmetric state, and the z it is centred on: the
    whole axisymmetric domain, or with ``margin`` the body plus ``margin`` (``cropped_domain``)."""
    if z_symmetry not in Z_SYMMETRIES:
        raise ConfigError(f"bridge.z_symmetry must be one of {Z_SYMMETRIES}, got {z_symmetry!r}")
    h = grid2d.h if h is None else h
    if not h > 0.0:
        raise ConfigError(f"bridge.h must be positive, got {h!r}")
    centre = body_centre_z(grid2d, u)
    asymmetry = 0.0 if grid2d.mirror else _symmetric_about(grid2d, u, centre)
    if z_symmetry == "mirror" and asymmetry > SYMMETRY_TOLERANCE:
        raise ConfigError(f"bridge.z_symmetry: the state is not symmetric about its centroid z = {centre:.4g} "
                          f"(max |phi(zc + t) - phi(zc - t)| = {asymmetry:.2g}); use periodic")
    mirror_z = z_symmetry == "mirror" or (z_symmetry == "auto" and asymmetry <= SYMMETRY_TOLERANCE)
    walls = WALLS * h
    rho_max, z_low, z_high = cropped_domain(grid2d, u, margin)
    n_r = int(math.ceil((rho_max + walls) / h))
    odd = m is not None and m % 2 == 1
    n_x = 2 * n_r if odd else n_r
    if mirror_z:
        half = min(centre - z_low, z_high - centre)
        n_z = int(math.ceil((half + walls) / h))
    else:
        centre = 0.5 * (z_low + z_high)
        n_z = 2 * int(math.ceil((0.5 * (z_high - z_low) + walls) / h))
    symmetry = ("periodic" if odd else "mirror", "mirror", "mirror" if mirror_z else "periodic")
    grid = CartesianGrid((n_x, n_r, n_z), h, symmetry, workers=workers)
    grid.check_memory()
    return grid, centre


def azimuthal_field(grid: CartesianGrid, m: int) -> np.ndarray:
    """cos(m theta) at the nodes (theta about the z axis; 1 on the axis itself for m = 0)."""
    x, y, _ = grid.coordinates()
    angle = np.arctan2(y, x)
    return np.broadcast_to(np.cos(m * angle), grid.shape)


def domain_region(grid2d, grid: CartesianGrid, z_centre: float,
                  domain: tuple[float, float, float] | None = None) -> np.ndarray:
    """The Cartesian nodes inside the axisymmetric domain (rho <= r_max, z within its nodes'
    range, reflected for a mirrored grid), or inside its part ``domain`` (``cropped_domain``):
    the unknowns; outside, the axisymmetric model's ghosts hold phi = -1 and so do the
    Cartesian model's walls."""
    x, y, z = grid.coordinates()
    zz = z + z_centre
    rho_max, low, high = domain or cropped_domain(grid2d, None, None)
    tolerance = 1e-9 * grid2d.h
    inside = (x**2 + y**2 <= (rho_max + tolerance) ** 2) & (zz >= low - tolerance) & (zz <= high + tolerance)
    return np.broadcast_to(inside, grid.shape)


def model_for(problem, grid: CartesianGrid, z_centre: float,
              domain: tuple[float, float, float] | None = None) -> CartesianModel:
    """The Cartesian model with the axisymmetric problem's parameters and domain (or its part)."""
    return CartesianModel(grid, eps=problem.eps, alpha=problem.alpha, beta=problem.beta, kappa=problem.kappa,
                          m_volume=problem.m_volume, m_area=problem.m_area, c0=float(getattr(problem, "c0", 0.0)),
                          region=domain_region(problem.grid, grid, z_centre, domain))


def embed(problem, u: np.ndarray, *, mode: np.ndarray | None = None, m: int | None = None,
          amplitude: float = 0.0, h: float | None = None, z_symmetry: str = "auto", workers: int = 1,
          margin: float | None = None) -> Embedded:
    """The axisymmetric state ``u`` of ``problem`` (a phase-field Problem) on a Cartesian grid,
    plus ``amplitude`` times ``mode(r, z) cos(m theta)`` (``mode`` unit in its sector's metric:
    the amplitude is then the perturbation's L2 norm over the body). With ``margin`` the box
    holds the body and that much space around it, not the whole axisymmetric domain."""
    grid2d = problem.grid
    u = np.asarray(u, dtype=np.float64).reshape(grid2d.shape)
    if (mode is None) != (m is None):
        raise ConfigError("bridge.mode: a mode needs its sector m and an m needs its mode")
    if m is not None and (int(m) != m or m < 0):
        raise ConfigError(f"bridge.mode: the sector m must be an integer >= 0, got {m!r}")
    grid, centre = box_for(grid2d, u, h=h, m=m, z_symmetry=z_symmetry, workers=workers, margin=margin)
    field = sample(grid2d, u, grid, centre)
    if mode is not None:
        push = sample(grid2d, np.asarray(mode).reshape(grid2d.shape), grid, centre, fill=0.0,
                      parity=-1 if m % 2 else 1)
        field = field + amplitude * push * azimuthal_field(grid, m)
    model = model_for(problem, grid, centre, cropped_domain(grid2d, u, margin))
    return Embedded(model, model.clamped(field.ravel()), centre, m, amplitude)


def stored_mode(branch, row: int, m: int) -> np.ndarray:
    """The azimuthal eigenvector psi(r, z) that point ``row`` of a branch file stores for sector
    ``m`` (columns unstable_sector and mode_3d, dataset /modes); refused naming bridge.mode."""
    points = branch.points
    sector = int(points["unstable_sector"][row]) if "unstable_sector" in points else -1
    index = int(points["mode_3d"][row]) if "mode_3d" in points else -1
    if index < 0 or branch.vectors is None:
        raise ConfigError(f"bridge.mode: point {row} stores no azimuthal eigenmode"
                          + (f" (its unstable sector is m = {sector})" if sector >= 0 else ""))
    if sector != m:
        raise ConfigError(f"bridge.mode: point {row} stores the mode of sector m = {sector}, not m = {m}")
    return np.asarray(branch.vectors("modes", index))


def point_problem(branch, row: int):
    """The axisymmetric problem of point ``row``: the scene's, at the point's beta (and alpha,
    c0 when the branch records them)."""
    from vesicle.continuation.start import problem_for

    points = branch.points
    problem = problem_for(branch.scene, branch.grid, 0.0, beta=float(points["beta"][row]))
    changes = {key: float(points[key][row]) for key in ("alpha", "c0")
               if key in points and math.isfinite(float(points[key][row]))}
    return dataclasses.replace(problem, **changes)


def embed_point(branch, label: int, *, m: int | None = None, amplitude: float = 0.0, **options) -> Embedded:
    """The point with ``label`` of a branch (vesicle.io.branch_reader.read_branch), optionally pushed along its
    stored azimuthal eigenmode of sector ``m``."""
    try:
        row = branch.labelled(label)
    except KeyError as error:
        raise ConfigError(f"bridge.label: {error.args[0]}") from None
    mode = stored_mode(branch, row, m) if m is not None else None  # the cheap refusal first
    problem = point_problem(branch, row)
    return embed(problem, branch.phi(row), mode=mode, m=m, amplitude=amplitude, **options)
