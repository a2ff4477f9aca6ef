"""The methods of the one loop on the models that implement the protocol (issue 21, tests:
"every method and both models of the toy systems run through the one loop"): the toy fold
(tests/toy_systems.py), the sharp model (``SharpSystem``) and, elsewhere, the phase field
(tests/test_natural_engine.py). ``Natural`` moves p by exactly its step and holds it there;
it reaches the fold only up to its smallest step and never passes it, where
``PseudoArclength`` goes round it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from test_sharp_model_continuation import stomatocyte
from toy_systems import fold_point, fold_system

from vesicle.continuation import algebra as al
from vesicle.continuation.methods import Natural, PseudoArclength
from vesicle.models.phasefield.constrained import KKTOptions
from vesicle.models.sharp.system import SharpSystem

SETTINGS = SimpleNamespace(step=0.1, step_min=1e-4, step_max=0.2, arclength_step=0.1,
                           arclength_step_min=1e-4, arclength_step_max=1.0)


def follow(method, point, norm, count=80):
    """The loop's step control with ``method``, until its step falls below its smallest."""
    options, s, points = al.ArclengthOptions(), method.first, [point]
    for _ in range(count):
        new, signals = al.step(points[-1], s, norm, options, method)
        if new is None:
            s *= options.shrink
            if s < method.smallest:
                break
            continue
        points.append(new)
        s = min(abs(al.suggest_step(signals, options)), method.largest_step(new))
    return points


def test_natural_steps_hold_the_parameter_and_stop_short_of_the_toy_fold():
    system = fold_system(-1.0)
    norm = al.default_norm(system)
    start = al.start(system, fold_point(-1.0), None, norm, direction=1)
    points = follow(Natural(SETTINGS), start, norm)
    p = np.array([q.p for q in points])
    assert np.all(np.diff(p) > 0) and p[-1] < 0 < p[-1] + 5e-3  # up to the fold, not past
    for q in points:  # each is the stable stationary point at its p, x1 = sqrt(-p) > 0,
        x1 = np.sqrt(-q.p)  # to Newton's tolerance over the fold's 1/x1
        assert q.state.u[0] > 0 and abs(q.state.u[0] - x1) <= 1e-6 / x1
        assert q.morse_index == 0
    arc = follow(PseudoArclength(SETTINGS), start, norm, count=40)
    assert any(q.tangent.p < 0 for q in arc) and arc[-1].morse_index == 1  # round the fold


@pytest.mark.parametrize("method", [Natural, PseudoArclength])
def test_both_methods_follow_the_sharp_stomatocyte(method):
    """v from the stomatocyte's start up 0.02: the same states where both land on one v."""
    model, y = stomatocyte()
    system = SharpSystem(model, "v", KKTOptions(tolerance=1e-11, constraint_tolerance=1e-12,
                                                route="bordered"))
    norm = al.default_norm(system)
    n = model.unknowns
    start = al.start(system, y[:n], y[n:], norm, direction=1)
    settings = SimpleNamespace(**{**vars(SETTINGS), "step": 0.005, "step_max": 0.005})
    points = follow(method(settings), start, norm, count=4)
    assert len(points) == 5 and all(q.p > start.p for q in points[1:])
    if method is Natural:
        assert np.allclose(np.diff([q.p for q in points]), 0.005, rtol=0, atol=1e-12)
    ends = al.start(system.at(points[-1].p), points[-1].state.u, points[-1].state.lam, norm)
    assert abs(ends.energy - points[-1].energy) <= 1e-10 * abs(points[-1].energy)
