"""Natural continuation as a method of the one loop (issue 21, items 1-2): in a version-2
scene with exact constraints, ``continuation.method: natural`` runs the arclength driver's
loop with ``methods.Natural`` (a step in the parameter, corrected by KKT Newton at that
fixed parameter). It then has what the loop has: any parameter, the Morse index, labels,
the jump where a stable branch ends, tangents in the file, an exact resume. Its points lie
on the arclength branch; where both methods solve at the same parameter value, they agree
to Newton's tolerance."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT
from test_arclength_kills import _stop_after, assert_same_run

import vesicle
from vesicle.continuation import algebra as al
from vesicle.continuation.methods import Natural, PseudoArclength, method_for
from vesicle.continuation.path_state import PathState
from vesicle.continuation.start import grid_for, problem_for
from vesicle.errors import Interrupted
from vesicle.models.phasefield.constrained import KKTOptions, VesicleSystem, newton
from vesicle.models.phasefield.kkt_linear import Workspace

TUTORIAL = ROOT / "configs" / "tutorial.yaml"
NATURAL = ["version=2", "continuation.method=natural", "solver.linear_solver=superlu"]
ARCLENGTH = ["version=2", "solver.linear_solver=superlu"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The tutorial (two legs, a fold each way) by both methods of the one loop."""
    out = tmp_path_factory.mktemp("natural-engine")
    return {name: vesicle.continue_branch(vesicle.load_scene(TUTORIAL, sets),
                                          path=out / f"{name}.h5")
            for name, sets in (("natural", NATURAL), ("arclength", ARCLENGTH))}


def test_a_version_2_natural_scene_runs_on_the_one_loop():
    scene = vesicle.load_scene(TUTORIAL, NATURAL)
    assert scene.kkt_path and scene.model.constraints == "exact"
    assert isinstance(method_for(scene), Natural)
    assert isinstance(method_for(vesicle.load_scene(TUTORIAL, ARCLENGTH)), PseudoArclength)
    # version 1 (every shipped scene) keeps the paper's penalty driver
    assert not vesicle.load_scene(TUTORIAL).kkt_path
    assert not vesicle.load_scene(TUTORIAL, NATURAL + ["model.constraints=penalty"]).kkt_path


def test_natural_stops_at_each_fold_and_jumps_where_arclength_locates_it(runs):
    nat, arc = runs["natural"], runs["arclength"]
    folds = sorted(float(p) for p, t in zip(arc.points["beta"], arc.points["type"],
                                            strict=True) if t == "LP")
    jumps = nat.jump_records()
    assert [j["kind"] for j in jumps][:2] == ["jump", "jump"]
    up, down = jumps[0], jumps[1]
    # natural cannot pass a fold: its last stable point lies just before the located fold
    # (within a few step_min), and the jump lands past it on the arclength's landing branch
    assert up["shape_from"] == "dimpled-disc" and up["shape_to"] == "torus"
    assert 0.0 < folds[-1] - up["beta_before"] < 5e-3
    assert down["shape_from"] == "torus" and down["shape_to"] == "dimpled-disc"
    assert 0.0 < down["beta_before"] - folds[0] < 5e-3
    assert all(m == 0 for m in nat.points["morse_index"])  # natural stays on stable parts
    assert nat.tangent(0) is not None  # the loop's file: tangents for restarts


def test_both_methods_agree_where_both_solve_at_one_parameter_value(runs):
    """The start and the two legs' ends are solved at the same beta by both methods."""
    nat, arc = runs["natural"], runs["arclength"]
    for kind in ("start", "end"):
        a = [(round(float(b), 9), float(w)) for b, w, k in zip(
            nat.points["beta"], nat.points["W"], nat.points["kind"], strict=True) if k == kind]
        b = dict((round(float(b), 9), float(w)) for b, w, k in zip(
            arc.points["beta"], arc.points["W"], arc.points["kind"], strict=True) if k == kind)
        assert a and all(abs(w - b[beta]) <= 1e-9 * abs(w) for beta, w in a), (a, b)


def test_every_natural_point_lies_on_the_arclength_branch(runs):
    """Newton at each natural point's beta from the arclength point nearest on the same
    side of the jump converges to the natural state, to Newton's tolerance."""
    nat, arc = runs["natural"], runs["arclength"]
    scene = vesicle.load_scene(TUTORIAL, ARCLENGTH)
    grid, parameter = grid_for(scene), al.parameter("beta")
    kkt = KKTOptions(tolerance=scene.solver.tolerance, linear_solver="superlu")
    workspace = Workspace("superlu")
    z_centre = PathState.from_json(nat.points["state"][0]).z_centre
    stable = [i for i in range(len(arc)) if arc.points["morse_index"][i] == 0]
    checked = 0
    for i in range(len(nat)):
        beta, shape = float(nat.points["beta"][i]), nat.points["shape"][i]
        near = min((j for j in stable if arc.points["shape"][j] == shape),
                   key=lambda j: abs(float(arc.points["beta"][j]) - beta))
        if abs(float(arc.points["beta"][near]) - beta) > 0.05:
            continue
        system = VesicleSystem(parameter.apply(problem_for(scene, grid, z_centre), beta), kkt,
                               workspace, parameter)
        lam = np.array([arc.points[f"lambda_{n}"][near] for n in system.names], dtype=float)
        result = newton(system, arc.phi(near).ravel(), lam)
        assert result.converged
        assert np.max(np.abs(result.state.u - nat.phi(i).ravel())) < 1e-6, (i, beta)
        checked += 1
    assert checked >= 10


def test_natural_follows_a_parameter_other_than_beta(tmp_path):
    """c0 on the sphere's scene, free area: the natural leg ends at the arclength's state."""
    sets = ["domain.mirror=true", "domain.r_max=0.8", "domain.z_length=0.8", "grid.m=40",
            "grid.n=40", "model.eps=0.04", "model.m_area=0", "continuation.parameter=c0",
            "continuation.legs=[{to: 1.0}]", "continuation.stability=none",
            "solver.linear_solver=superlu", "version=2"]
    ends = {}
    for method in ("natural", "arclength"):
        scene = vesicle.load_scene(ROOT / "configs" / "sphere.yaml",
                                   sets + [f"continuation.method={method}"])
        branch = vesicle.continue_branch(scene, path=tmp_path / f"{method}.h5")
        assert branch.points["kind"][-1] == "end" and branch.points["c0"][-1] == 1.0
        ends[method] = float(branch.points["W"][-1])
    assert abs(ends["natural"] - ends["arclength"]) <= 1e-9 * ends["arclength"]


@pytest.mark.parametrize("count", [3, 5, 9])
def test_a_stopped_natural_run_resumes_to_the_same_file(runs, tmp_path, count):
    """3 before the first fold, 5 after the jump's landing, 9 on the second leg."""
    path = tmp_path / "tutorial.h5"
    with pytest.raises(Interrupted):
        vesicle.continue_branch(vesicle.load_scene(TUTORIAL, NATURAL), path=path,
                                callback=_stop_after(count))
    assert len(vesicle.read_branch(path)) == count
    assert_same_run(vesicle.resume_branch(path), runs["natural"])


def test_a_natural_restart_from_a_label_reproduces_the_point(runs, tmp_path):
    """--from the landing of the first jump (JP): the point itself, then the torus branch
    up to the leg's end, by the loop's natural method."""
    nat = runs["natural"]
    row = list(nat.points["type"]).index("JP")
    origin = vesicle.Origin(nat.path, int(nat.points["label"][row]))
    scene = vesicle.restart_scene(origin, overrides=["continuation.legs=[{to: 6.3}]"])
    assert scene.kkt_path and isinstance(method_for(scene), Natural)
    again = vesicle.continue_branch(scene, path=tmp_path / "again.h5", origin=origin)
    assert abs(again.points["W"][0] - nat.points["W"][row]) <= 1e-10 * nat.points["W"][row]
    assert again.points["beta"][-1] == 6.3 and set(again.points["shape"]) == {"torus"}
