"""The estimator's warm chain keeps a previous point's box only while it is snug
(analysis/sharp.py, LOOSE_BOX): found by benchmarks/bench_sharp_bridge.py, where boxes fitted
to a long gourd were kept for the near-spherical gourd and the estimate came out 1.7% high."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vesicle.analysis.sharp import LOOSE_BOX, SharpEstimator
from vesicle.continuation.start import solve_scene
from vesicle.scene.loader import load_scene


@pytest.fixture(scope="module")
def discocyte():
    scene = load_scene("configs/tutorial.yaml", ["grid.m=32", "grid.n=32", "model.beta=5.6"])
    return scene, solve_scene(scene)


def loosened(warm, cells: int):
    """The same state on its box grown by ``cells`` nodes outwards in r and both ways in z
    (the new nodes outside the body, phi = -1)."""
    grid = warm.grid
    below = 0 if grid.mirror else cells
    bigger = dataclasses.replace(grid, m=grid.m + cells, n=grid.n + cells + below,
                                 z_origin=grid.z_origin - below * grid.h)
    u = -np.ones(bigger.shape)
    nr, nz = grid.shape
    u[:nr, below:below + nz] = np.asarray(warm.u).reshape(grid.shape)
    return dataclasses.replace(warm, grid=bigger, u=u.ravel(), older=None)


def test_a_loose_box_of_the_previous_point_is_refitted_and_a_snug_one_kept(discocyte):
    scene, solved = discocyte
    args = (scene, solved.problem, solved.result.u, solved.result.area_multiplier)
    estimator = SharpEstimator()
    first = estimator(*args)
    assert first.ok, first.reason
    fitted = [s.grid for s in first.solves[1:]]
    kept = estimator(*args, first)
    assert [s.grid for s in kept.solves[1:]] == fitted  # a snug box stays (the warm start)
    eps = solved.problem.eps
    cells = int(np.ceil(LOOSE_BOX * estimator.design.margin * eps * 1.2 / first.warm[0].grid.h))
    loose = dataclasses.replace(first, warm=tuple(loosened(w, cells) for w in first.warm))
    again = estimator(*args, loose)
    assert [s.grid for s in again.solves[1:]] == fitted  # refitted, not the loose boxes
    assert again.e == pytest.approx(first.e, rel=1e-6)
