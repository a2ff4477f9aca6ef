"""The one loop on a fitted box (issue 21, item 3: ``domain.auto`` by arclength). The path
works on a box of frame nodes fitted to the body; where the box rule asks for another box,
the kept points are copied onto it, the last point is polished there by KKT Newton and
recorded again (a step of length 0), and the box goes with the driver's state. The
tutorial on a 2.4 x 2.4 frame starts on a box of 38 of the frame's 48 rows, which grows to
the whole frame on the unstable part of the first leg."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import ROOT
from test_arclength_kills import _stop_after, assert_same_run

import vesicle
from vesicle.continuation import algebra as al
from vesicle.continuation.path_state import PathState
from vesicle.continuation.start import grid_for, problem_for
from vesicle.errors import Interrupted
from vesicle.models.phasefield.constrained import KKTOptions, VesicleSystem
from vesicle.models.phasefield.domain import Box, full_box
from vesicle.models.phasefield.kkt_linear import Workspace

TUTORIAL = ROOT / "configs" / "tutorial.yaml"
FRAME = ["version=2", "domain.r_max=2.4", "domain.z_length=2.4", "grid.m=48", "grid.n=48",
         "solver.linear_solver=superlu"]
AUTO = FRAME + ["domain.auto=true"]


def _box(branch, row: int) -> Box | None:
    stored = json.loads(branch.points["state"][row]).get("box")
    return None if stored is None else Box(*stored)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("auto")
    made = {}
    for name, sets in (("auto", AUTO), ("fixed", FRAME),
                       ("penalty", [s for s in AUTO if not s.startswith("version")])):
        made[name] = vesicle.continue_branch(vesicle.load_scene(TUTORIAL, sets),
                                             path=out / f"{name}.h5")
    return made


def _remeshes(branch) -> list[int]:
    """Rows where the path moved to another box: a step of length 0 at its prev's beta."""
    pts = branch.points
    return [i for i in range(1, len(branch)) if pts["kind"][i] == "step" and pts["step"][i] == 0
            and pts["beta"][i] == pts["beta"][pts["prev"][i]]]


def test_a_version_2_scene_with_a_fitted_box_runs_and_changes_its_box(runs):
    auto = runs["auto"]
    assert auto.scene.kkt_path and auto.scene.domain.auto
    assert _box(auto, 0) == Box(38, 0, 48)  # the penalty driver fits the same start box
    assert json.loads(runs["penalty"].points["state"][0])["box"] == [38, 0, 48]
    changes = _remeshes(auto)
    assert changes, "the box never changed"
    for row in changes:
        assert _box(auto, row) != _box(auto, row - 1)
    assert [t for t in auto.points["type"] if t in ("LP", "JP")] == ["LP", "JP"]
    assert list(auto.points["kind"]).count("end") == 2  # both legs reach their ends


def test_every_stored_state_is_an_equilibrium_on_its_own_box(runs):
    """phi of each path point, cut to the box its state names, is a KKT point there: the
    layouts (box in the driver, frame in the file) never mix."""
    auto = runs["auto"]
    scene = auto.scene
    frame, parameter = grid_for(scene), al.parameter("beta")
    kkt = KKTOptions(tolerance=scene.solver.tolerance, linear_solver="superlu")
    workspace = Workspace("superlu")
    z_centre = PathState.from_json(auto.points["state"][0]).z_centre
    checked = set()
    for row in range(len(auto)):
        if auto.points["kind"][row] not in ("start", "step", "end"):
            continue
        box = _box(auto, row) or full_box(frame)
        problem = parameter.apply(problem_for(scene, box.grid(frame), z_centre),
                                  float(auto.points["beta"][row]))
        system = VesicleSystem(problem, kkt, workspace, parameter)
        lam = np.array([auto.points[f"lambda_{n}"][row] for n in system.names], dtype=float)
        state = system.evaluate(box.extract(auto.phi(row)).ravel(), lam)
        assert system.converged(state), (row, box)
        assert np.all(auto.phi(row)[box.m:] == -1.0)  # the far field outside the box
        checked.add(box)
    assert len(checked) == 2


def test_the_fitted_start_is_the_penalty_drivers_to_its_penalty_error(runs):
    """The same start box and seed: the exact constraints' W and the penalties' agree to
    their O(1/M) (3.0e-4 of W measured); the fitted box itself changes W by 1.4% against
    the whole frame (the bulk's phi is not exactly -1: docs/continuation-engine.md)."""
    auto, penalty, fixed = (float(runs[k].points["W"][0]) for k in ("auto", "penalty", "fixed"))
    assert abs(auto - penalty) < 1e-3 * auto
    assert abs(auto - fixed) > 1e-3 * auto


def test_where_the_box_has_grown_to_the_frame_the_run_is_the_fixed_ones(runs):
    auto, fixed = runs["auto"], runs["fixed"]
    ends = [i for i in range(len(auto)) if auto.points["kind"][i] == "end"]
    fixed_ends = [i for i in range(len(fixed)) if fixed.points["kind"][i] == "end"]
    for a, f in zip(ends, fixed_ends, strict=True):
        assert _box(auto, a) is None
        assert auto.points["beta"][a] == fixed.points["beta"][f]
        assert abs(auto.points["W"][a] - fixed.points["W"][f]) <= 1e-9 * fixed.points["W"][f]


@pytest.mark.parametrize("offset", [0, 1])
def test_a_stop_at_a_box_change_resumes_to_the_same_file(runs, tmp_path, offset):
    """Stopped after the point that asks for the new box (0) or after its polished copy
    on the new box (1)."""
    reference = runs["auto"]
    count = _remeshes(reference)[0] + offset
    path = tmp_path / "auto.h5"
    with pytest.raises(Interrupted):
        vesicle.continue_branch(vesicle.load_scene(TUTORIAL, AUTO), path=path,
                                callback=_stop_after(count))
    assert len(vesicle.read_branch(path)) == count
    assert_same_run(vesicle.resume_branch(path), reference)
