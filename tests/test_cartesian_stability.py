"""Stability of Cartesian states (vesicle.models.cartesian.stability): LOBPCG against Lanczos on
the constrained Hessian, the sphere's multiplets, the rigid motions of each box found and
excluded, the Morse index, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse.linalg import LinearOperator, eigsh

from vesicle.errors import ConfigError
from vesicle.models.cartesian import CartesianGrid, CartesianModel, RelaxSettings, newton_krylov
from vesicle.models.cartesian.seeds import ellipsoid_field, ellipsoid_for, sphere_field, sphere_radius
from vesicle.models.cartesian.stability import StabilitySettings, rigid_fields, spectrum


def lanczos_reference(model: CartesianModel, x: np.ndarray, k: int) -> np.ndarray:
    """The k lowest eigenvalues of P Hess E P / w on the constraints' tangent space by ARPACK,
    the constraint directions pushed far up the spectrum."""
    lin = model.linearize(x)
    w, n = model.grid.weight, model.size
    basis, _ = np.linalg.qr(np.column_stack([model.volume_gradient(), lin.area_gradient.ravel()]))

    def matvec(v):
        v = np.ravel(v)
        along = basis @ (basis.T @ v)
        y = lin.hessp(v - along) / w
        return y - basis @ (basis.T @ y) + 1e7 * along

    values = eigsh(LinearOperator((n, n), matvec=matvec, dtype=np.float64), k=k, which="SA", tol=1e-10)[0]
    return np.sort(values)


def test_lobpcg_matches_lanczos_on_an_indefinite_constrained_hessian():
    """Away from equilibrium (an ellipsoid's tanh profile twice too wide) the Hessian has
    negative directions: both methods find the same lowest eigenvalues (observed -161, -120,
    75, ...) and the same count below zero."""
    grid = CartesianGrid((10, 9, 8), 0.14, ("mirror",) * 3)
    model = CartesianModel(grid, eps=0.15, alpha=1.1, beta=5.9, m_volume=30.0, m_area=20.0, c0=0.5)
    x = ellipsoid_field(grid, ellipsoid_for(1.1, (1.25, 1.0, 0.8)), 0.3).ravel()
    result = spectrum(model, x, StabilitySettings(count=5, tolerance=1e-6))
    reference = lanczos_reference(model, x, 5)
    assert result.converged, result.residuals
    np.testing.assert_allclose(result.values, reference, rtol=1e-6, atol=1e-6 * np.abs(reference).max())
    assert result.morse_index() == int(np.sum(reference < 0.0)) > 0
    # the vectors are unit in the metric and on the constraints' tangent space
    w = grid.weight
    np.testing.assert_allclose(w * np.sum(result.vectors**2, axis=0), 1.0, rtol=1e-10)
    assert np.abs(result.vectors.sum(axis=0)).max() < 1e-8 * np.abs(result.vectors).sum(axis=0).min()


@pytest.fixture(scope="module")
def sphere_eighth():
    eps = 0.1
    radius = sphere_radius(1.1)
    grid = CartesianGrid.cube(16, radius + 6 * eps)
    model = CartesianModel(grid, eps=eps, alpha=1.1, beta=1.0, m_area=0.0)
    relaxed = newton_krylov(model, sphere_field(grid, radius, eps).ravel(), RelaxSettings(tolerance=1e-8))
    assert relaxed.converged
    return model, relaxed.x, radius


def test_sphere_is_stable_with_its_multiplets(sphere_eighth):
    """On the eighth box the sphere's l = 2 modes even in x, y, z are a pair (x^2 - y^2 and
    3z^2 - r^2, the cubic grid keeps them degenerate), the l = 4 ones a pair and a single;
    l odd is odd in some axis. The pair's value is the sharp interface's
    eps (l-1)(l+2) l(l+1) / R^4 to O(eps/R): observed 17.66 against 14.27 (ratio 1.24) at
    eps = 0.1, 7.48 against 7.14 (1.05) at eps = 0.05."""
    model, x, radius = sphere_eighth
    result = spectrum(model, x, StabilitySettings(count=5))
    assert result.converged and result.rigid == [] and result.morse_index() == 0 and result.complete
    v = result.values
    assert v[1] - v[0] < 1e-6 * v[0]
    assert v[3] - v[2] < 1e-6 * v[2] and 1e-4 * v[2] < v[4] - v[3] < 0.01 * v[2]
    sharp = model.eps * 4 * 6 / radius**4
    assert 1.1 < v[0] / sharp < 1.4
    sharp4 = model.eps * 3 * 6 * 4 * 5 / radius**4
    assert 1.0 < v[2] / sharp4 < 1.4


@pytest.fixture(scope="module")
def sphere_half_box():
    """A sphere (volume held, area free) on the half box: periodic in x and y, mirror in z."""
    eps, h = 0.12, 0.1
    grid = CartesianGrid((20, 20, 10), h, ("periodic", "periodic", "mirror"))
    model = CartesianModel(grid, eps=eps, alpha=0.3, beta=1.0, m_area=0.0)
    seed = ellipsoid_field(grid, ellipsoid_for(0.3, (1.2, 1.0, 0.9)), eps).ravel()
    relaxed = newton_krylov(model, seed, RelaxSettings(tolerance=1e-7))
    assert relaxed.converged
    return model, relaxed.x


def test_rigid_modes_are_found_and_excluded(sphere_half_box):
    """The half box allows translations in x and y (z is a mirror axis) and the rotation about
    z, trivial for a sphere: two rigid modes. Computed without exclusion they are the two
    eigenvalues near zero, labelled rigid; excluded, the rest of the spectrum is unchanged."""
    model, x = sphere_half_box
    labelled = spectrum(model, x, StabilitySettings(count=2, exclude_rigid=False))
    excluded = spectrum(model, x, StabilitySettings(count=2))
    assert labelled.rigid == ["tx", "ty"] and excluded.rigid == ["tx", "ty"]
    assert labelled.converged and excluded.converged
    assert list(labelled.rigid_mask) == [True, True, False, False]
    free = labelled.free_values
    assert np.abs(labelled.values[:2]).max() < 0.01 * free[0]
    assert all(abs(q) < 0.02 * free[0] for q in labelled.rigid_rayleigh.values())
    np.testing.assert_allclose(excluded.values, free, rtol=1e-6)
    assert excluded.morse_index() == labelled.morse_index() == 0
    # l = 2 even in z: three modes, split only by the grid
    assert free[1] - free[0] < 0.02 * free[0]


@pytest.mark.parametrize("symmetry, axes, names", [
    (("periodic",) * 3, (1.3, 1.0, 0.8), ["tx", "ty", "tz", "rx", "ry", "rz"]),
    (("periodic",) * 3, (1.0, 1.0, 1.0), ["tx", "ty", "tz"]),
    (("periodic", "periodic", "mirror"), (1.3, 1.0, 0.8), ["tx", "ty", "rz"]),
    (("mirror", "periodic", "mirror"), (1.3, 1.0, 0.8), ["ty"]),
    (("mirror",) * 3, (1.3, 1.0, 0.8), []),
])
def test_the_rigid_motions_each_box_allows(symmetry, axes, names):
    grid = CartesianGrid((20, 20, 20), 0.1, symmetry)
    model = CartesianModel(grid, eps=0.12, alpha=0.4, beta=1.0)
    x = ellipsoid_field(grid, ellipsoid_for(0.4, axes), 0.12).ravel()
    fields = rigid_fields(model, x)
    assert list(fields) == names
    # a translation field is the derivative: its sum over a periodic axis vanishes
    for name in names:
        if name.startswith("t"):
            assert abs(fields[name].sum()) < 1e-9 * np.abs(fields[name]).sum()


def test_a_tube_through_the_box_does_not_translate_along_it():
    grid = CartesianGrid((16, 16, 8), 0.1, ("periodic", "periodic", "mirror"))
    model = CartesianModel(grid, eps=0.12, alpha=0.4, beta=1.0)
    _, y, z = grid.coordinates()
    tube = np.tanh((0.4 - np.sqrt(y**2 + z**2)) / (math.sqrt(2) * 0.12)) * np.ones(grid.shape)
    assert list(rigid_fields(model, tube.ravel())) == ["ty"]


def test_bad_stability_settings_are_refused_naming_the_key():
    with pytest.raises(ConfigError, match="stability.count"):
        StabilitySettings(count=0)
    model = CartesianModel(CartesianGrid.cube(6, 1.0), eps=0.2, alpha=0.5, beta=1.0)
    with pytest.raises(ConfigError, match="stability.count"):
        spectrum(model, -np.ones(model.size), StabilitySettings(count=80))


def test_hitting_the_iteration_cap_is_reported(sphere_eighth, caplog):
    """Two LOBPCG iterations cannot reach 1e-10: the spectrum says it stopped at
    stability.max_iterations (capped, a note, a warning); with room it is neither."""
    model, x, _ = sphere_eighth
    with caplog.at_level("WARNING"):
        capped = spectrum(model, x, StabilitySettings(count=3, tolerance=1e-10, max_iterations=2))
    assert capped.capped and not capped.converged and capped.iterations == 2
    assert any("stability.max_iterations = 2" in note for note in capped.notes)
    assert "stability.max_iterations = 2" in caplog.text
    free = spectrum(model, x, StabilitySettings(count=3))
    assert free.converged and not free.capped and free.iterations < 500
    assert not any("max_iterations" in note for note in free.notes)
    with pytest.raises(ConfigError, match="stability.max_iterations"):
        StabilitySettings(max_iterations=0)
