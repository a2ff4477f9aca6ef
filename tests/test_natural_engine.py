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


def test_natural_locates_each_fold_as_arclength_does_and_jumps_from_it(runs):
    """Natural cannot step past a fold; one arclength step from its last point goes round
    it, and the fold is located and jumped from as on an arclength path: the same LP and
    the same landing, to the location's tolerance."""
    nat, arc = runs["natural"], runs["arclength"]

    def specials(branch, kind):
        return sorted({round(float(p), 8) for p, t in zip(branch.points["beta"],
                                                          branch.points["type"], strict=True)
                       if t == kind})

    assert specials(nat, "LP") == specials(arc, "LP") and len(specials(nat, "LP")) == 2
    assert specials(nat, "JP") == specials(arc, "JP")
    up, down = nat.jump_records()[:2]
    assert (up["shape_from"], up["shape_to"]) == ("dimpled-disc", "torus")
    assert (down["shape_from"], down["shape_to"]) == ("torus", "dimpled-disc")
    path = [i for i, k in enumerate(nat.points["kind"]) if k in ("start", "step", "end")]
    assert all(nat.points["morse_index"][i] == 0 for i in path)  # natural: stable parts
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
    """Newton at each natural path point's beta from the arclength point nearest on the
    same side of the jump converges to the natural state, to Newton's tolerance."""
    nat, arc = runs["natural"], runs["arclength"]
    scene = vesicle.load_scene(TUTORIAL, ARCLENGTH)
    grid, parameter = grid_for(scene), al.parameter("beta")
    kkt = KKTOptions(tolerance=scene.solver.tolerance, linear_solver="superlu")
    workspace = Workspace("superlu")
    z_centre = PathState.from_json(nat.points["state"][0]).z_centre
    stable = [i for i in range(len(arc)) if arc.points["morse_index"][i] == 0]
    checked = 0
    for i in range(len(nat)):
        if nat.points["kind"][i] not in ("start", "step", "end"):
            continue  # a fold's state is only as sharp as its location (1.9e-6 at the LP)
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
