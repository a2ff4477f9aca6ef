"""The bridge from 2D (vesicle.continuation.cartesian_bridge): an axisymmetric equilibrium of the (r, z)
model embedded into the Cartesian grid is an equilibrium there to the axisymmetric model's
discretisation error, with its energy; the 3D eigenvalues are the m-sector eigenvalues; a
sector's eigenvector pushed into 3D has its eigenvalue as Rayleigh quotient; bad input.

The scene: a prolate vesicle (v = 0.91, eps = 0.08, R/eps = 8) on the z-mirrored (r, z)
domain, solved at h = 0.02 and 0.0133 (h/eps = 0.25, 0.17); its second-order error is
removed by Richardson extrapolation. The Cartesian model, spectral, is converged at
h/eps = 0.6 (the Cartesian W changes by 6e-5 from h = 0.04 to 0.027)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from vesicle.continuation.cartesian_bridge import azimuthal_field, embed, sample, stored_mode
from vesicle.continuation.start import solve_scene
from vesicle.errors import ConfigError
from vesicle.models.cartesian import RelaxSettings, StabilitySettings, newton_krylov, spectrum
from vesicle.models.phasefield import sector_stability
from vesicle.scene.loader import load_scene

SCENE = ["model.eps=0.08", "model.beta=5.5", "seed.shape=spheroid", "seed.branch=prolate",
         "domain.r_max=0.96", "domain.z_length=1.44", "domain.mirror=true"]
LEVELS = (48, 72)  # radial intervals: h = 0.02, 0.0133
H_3D = 0.048


def richardson(coarse, fine, h_coarse, h_fine):
    """The h -> 0 limit of a quantity with an O(h^2) error."""
    return fine + (fine - coarse) * h_fine**2 / (h_coarse**2 - h_fine**2)


@pytest.fixture(scope="module")
def axisymmetric():
    """Per level: the solved problem, its state and its z-even sector spectra m = 0..4."""
    levels = []
    for m in LEVELS:
        solved = solve_scene(load_scene(None, [*SCENE, f"grid.m={m}", f"grid.n={int(1.5 * m)}"]))
        assert solved.result.converged
        problem, u = solved.problem, solved.result.u
        sectors = sector_stability.analyse_sectors(problem, u, m_max=4, count=3, unfold_mirror=False, warn=False)
        levels.append(SimpleNamespace(problem=problem, u=u, h=problem.grid.h,
                                      sectors={s.m: s for s in sectors.sectors}))
    return levels


@pytest.fixture(scope="module")
def embedded(axisymmetric):
    fine = axisymmetric[-1]
    state = embed(fine.problem, fine.u, h=H_3D)
    relaxed = newton_krylov(state.model, state.x, RelaxSettings(tolerance=1e-7))
    assert relaxed.converged
    return state, relaxed


@pytest.fixture(scope="module")
def spectrum_3d(embedded):
    state, relaxed = embedded
    return spectrum(state.model, relaxed.x, StabilitySettings(count=3))


def test_the_box_follows_the_states_symmetry(axisymmetric, embedded):
    state, _ = embedded
    assert state.model.grid.symmetry == ("mirror", "mirror", "mirror")
    assert state.z_centre == 0.0  # the mirrored domain's plane
    grid2d = axisymmetric[-1].problem.grid
    odd = embed(axisymmetric[-1].problem, axisymmetric[-1].u, h=H_3D, mode=np.zeros(grid2d.shape), m=1)
    assert odd.model.grid.symmetry == ("periodic", "mirror", "mirror")
    assert odd.model.grid.shape[0] == 2 * state.model.grid.shape[0]


def test_an_embedded_equilibrium_is_one_in_3d_with_the_same_energy(axisymmetric, embedded):
    """The relaxation from the embedded state takes few Newton steps and moves the field by
    the axisymmetric model's discretisation error; W agrees with the extrapolated 2D W
    (observed: 30.9210 against 30.9206, 1.3e-5)."""
    state, relaxed = embedded
    model = state.model
    assert relaxed.iterations <= 12
    moved = np.sqrt(model.grid.weight * np.sum((relaxed.x - state.x) ** 2))
    assert moved < 0.02  # observed 0.010 against |phi|_2 = 2.3
    w3 = model.parts(relaxed.x).bending
    coarse, fine = (level.problem.parts(level.u).bending for level in axisymmetric)
    w2 = richardson(coarse, fine, axisymmetric[0].h, axisymmetric[1].h)
    assert abs(w3 - w2) < 2e-4 * w2, (w3, w2, coarse, fine)
    assert abs(w3 - fine) < abs(w3 - coarse)
    # it stays axisymmetric: the field on the x axis and on the diagonal agree as functions of r
    assert axisymmetry_defect(model.grid, relaxed.x.reshape(model.grid.shape)) < 1e-3


def axisymmetry_defect(grid, u) -> float:
    from scipy.interpolate import CubicSpline

    x = grid.axis(0)
    radius = np.sqrt(x**2 + (grid.h / 2) ** 2)  # the nodes next to the x axis
    diagonal = np.sqrt(2.0) * x
    inside = diagonal < radius[-1]
    worst = 0.0
    for k in range(u.shape[2]):
        along = CubicSpline(radius, u[:, 0, k])(diagonal[inside])
        worst = max(worst, float(np.abs(u[np.arange(x.size), np.arange(x.size), k][inside] - along).max()))
    return worst


def test_3d_eigenvalues_are_the_sector_eigenvalues(axisymmetric, spectrum_3d):
    """The eighth box holds cos(m theta) for even m and the z-even perturbations: its lowest
    three are the extrapolated sectors' m = 2, m = 0, m = 2 (observed 10.12, 38.85, 85.92
    against 10.10, 38.89, 85.94), no rigid mode (x, y, z are mirror axes), Morse index 0."""
    result = spectrum_3d
    assert result.converged and result.rigid == [] and result.morse_index() == 0
    coarse, fine = axisymmetric

    def limit(m, i):
        return richardson(coarse.sectors[m].eigenvalues[i], fine.sectors[m].eigenvalues[i], coarse.h, fine.h)

    expected = sorted([limit(2, 0), limit(0, 0), limit(2, 1)])
    np.testing.assert_allclose(result.values, expected, rtol=5e-3)
    # and not the unextrapolated coarse level's (its error is larger than the tolerance)
    assert abs(result.values[1] - coarse.sectors[0].eigenvalues[0]) > 0.02 * result.values[1]


def test_a_pushed_sector_mode_has_its_eigenvalue_in_3d(axisymmetric, embedded, spectrum_3d):
    """psi(r, z) cos(2 theta) from the 2D sector m = 2 is nearly the 3D eigenvector: its
    Rayleigh quotient under the 3D Hessian at the relaxed state is at least the lowest 3D
    eigenvalue and within 8% of the sector's eigenvalue (observed 10.88 against 10.18 and
    10.12). At the embedded state itself the quotient is 3898: the 2D profile's O(h^2) error,
    invisible to W, is not to Hess E (its fourth derivatives)."""
    fine = axisymmetric[-1]
    sector = fine.sectors[2]
    state, relaxed = embedded
    grid = state.model.grid
    psi = state.model.masked(sample(fine.problem.grid, sector.softest, grid, state.z_centre, fill=0.0)
                             * azimuthal_field(grid, 2)).ravel()
    assert grid.weight * np.vdot(psi, psi) == pytest.approx(1.0, rel=1e-4)  # unit in the sector metric
    lin = state.model.linearize(relaxed.x)
    quotient = np.vdot(psi, lin.hessp(psi)) / (grid.weight * np.vdot(psi, psi))
    lowest = spectrum_3d.values[0]
    assert lowest <= quotient < 1.08 * sector.eigenvalues[0], (lowest, quotient, sector.eigenvalues[0])
    pushed = embed(fine.problem, fine.u, h=H_3D, mode=sector.softest, m=2, amplitude=0.05)
    # the push is 0.05 psi cos(2 theta): odd under the swap x <-> y, of L2 norm 0.05
    change = (pushed.x - state.x).reshape(grid.shape)
    np.testing.assert_allclose(change, -change.transpose(1, 0, 2), atol=1e-12)
    assert np.sqrt(grid.weight * np.sum(change**2)) == pytest.approx(0.05, rel=1e-3)


def test_bad_bridge_input_is_refused_naming_the_key(axisymmetric):
    fine = axisymmetric[-1]
    with pytest.raises(ConfigError, match="bridge.z_symmetry"):
        embed(fine.problem, fine.u, z_symmetry="odd")
    with pytest.raises(ConfigError, match="bridge.mode"):
        embed(fine.problem, fine.u, m=2)
    branch = SimpleNamespace(points={"unstable_sector": np.array([-1, 1]), "mode_3d": np.array([-1, 0])},
                             vectors=lambda kind, row: np.zeros(fine.problem.grid.shape))
    with pytest.raises(ConfigError, match="bridge.mode: point 0 stores no azimuthal eigenmode"):
        stored_mode(branch, 0, 1)
    with pytest.raises(ConfigError, match="bridge.mode: point 1 stores the mode of sector m = 1, not m = 2"):
        stored_mode(branch, 1, 2)
    assert stored_mode(branch, 1, 1).shape == fine.problem.grid.shape


def test_a_state_that_breaks_the_mirror_is_refused_naming_the_key():
    solved = solve_scene(load_scene(None, ["model.eps=0.08", "model.beta=5.5", "seed.shape=spheroid",
                                           "seed.branch=prolate", "domain.r_max=0.96", "domain.z_length=2.88",
                                           "grid.m=24", "grid.n=72"]))
    u = solved.result.u.copy()
    u[:, : u.shape[1] // 2] = -1.0  # cut the lower half off: no longer symmetric about the centroid
    with pytest.raises(ConfigError, match="bridge.z_symmetry: the state is not symmetric"):
        embed(solved.problem, u, z_symmetry="mirror")
    assert embed(solved.problem, u).model.grid.symmetry[2] == "periodic"


def test_a_cropped_box_holds_the_body_and_its_margin(axisymmetric, embedded):
    """bridge margin: the box is the body's extent plus the margin, within the domain (a margin
    wider than the domain gives the whole box back); the nodes beyond that part are walls."""
    from vesicle.models.phasefield.domain import body_extent

    fine = axisymmetric[-1]
    whole, _ = embedded
    eps = fine.problem.eps
    wide = embed(fine.problem, fine.u, h=H_3D, margin=10.0)
    assert wide.model.grid.shape == whole.model.grid.shape
    assert np.array_equal(wide.model.free, whole.model.free)
    # the body's extent (phi > -0.999) already holds its tanh tail: here the domain is
    # 2 eps wider than that, so a margin of eps / 2 crops it
    cropped = embed(fine.problem, fine.u, h=H_3D, margin=eps / 2)
    assert np.prod(cropped.model.grid.shape) < 0.9 * np.prod(whole.model.grid.shape)
    r_top, _, z_top = body_extent(fine.problem.grid, fine.u)
    x, y, z = cropped.model.grid.coordinates()
    free = np.broadcast_to(cropped.model.free > 0.0, cropped.model.grid.shape)
    rho = np.broadcast_to(np.hypot(x, y), free.shape)[free]
    height = np.broadcast_to(np.abs(z + cropped.z_centre), free.shape)[free]
    assert rho.max() <= r_top + eps / 2 + 1e-9 and height.max() <= z_top + eps / 2 + 1e-9
    assert rho.max() > r_top + eps / 2 - H_3D  # and no tighter than asked
    with pytest.raises(ConfigError, match="bridge.margin"):
        embed(fine.problem, fine.u, h=H_3D, margin=0.0)
