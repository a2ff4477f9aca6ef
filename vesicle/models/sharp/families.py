"""The sharp families of the shipped scenes (prolate, oblate, stomatocyte, torus) and the
converged state of one of them at a given reduced volume: the reference a phase-field point's
sharp estimates are measured against (benchmarks/bench_sharp_bridge.py), and the lines of the
(v, e) landscape (benchmarks/sharp_landscape.py).

``family_state(name, v)`` starts from the branch point of ``sharp-NAME`` nearest to v inside
a bracket of the branch (its v runs monotonically between the ends the scene found: a fold, a
limit shape, the poles' contact), continues in v to it by natural steps, refines the series
until its tail is below ``tail_max`` (1e-5, the bridge's), and reports e with 10 tail^2 as
its error (below 1e-9). Outside the branch's range it says why there is no state: the branch
ends there (its label and the v of the end).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from vesicle.models.sharp.branch import SharpBranch, refined
from vesicle.models.sharp.errors import SharpModelError
from vesicle.models.sharp.model import SharpModel
from vesicle.models.sharp.shape import neck_radius, tail

FAMILIES = ("prolate", "oblate", "stomatocyte", "torus")
"""The families of the shipped scenes ``sharp-NAME`` (c0 = 0)."""
HARD_ENDS = ("fold", "contact")
"""Ends of a branch that no continuation in v passes. A limit shape is where the scene's
``max_modes`` stopped resolving a neck or hole: more modes go further."""
RANGE_EXTENSION = 0.05
"""How far in v past a soft end (the scene's range, a limit shape) a state is continued, with
the series refined as the neck or hole narrows (the scenes start at v = 0.98, and the torus
ends where 64 modes stop resolving its hole)."""


_SOLVED: dict[tuple[str, float], list] = {}
"""The states family_state found, per (family, c0): the next v starts from the nearest of
them when it is nearer than the branch's points (a run of fat tori near their hole's closing
costs one long continuation, not one each). A cache of this process, like family_branch's."""
SOLVED_KEPT = 200


@functools.lru_cache(maxsize=16)
def family_branch(name: str, c0: float = 0.0) -> SharpBranch:
    """The branch of the shipped scene ``sharp-NAME`` at c0 (computed once per process)."""
    from vesicle.models.sharp.scene import load_scene, run_scene

    if name not in FAMILIES:
        raise SharpModelError(f"family: one of {', '.join(FAMILIES)}, not {name!r}")
    return run_scene(load_scene(f"sharp-{name}", (f"model.c0={c0!r}",)))


@dataclasses.dataclass(frozen=True)
class FamilyState:
    """A family's converged state at v, or why it has none (``reason``)."""

    family: str
    reduced_volume: float
    found: bool
    reason: str = ""
    reduced_energy: float = math.nan
    energy_error: float = math.nan
    """10 tail^2, the series' truncation error (docs/sharp-model.md, "Ends of a branch";
    tests/test_sharp_bridge.py holds it against a solve on more modes)."""
    morse_index: int = -1
    neck_radius: float = math.nan
    modes: int = 0
    model: SharpModel | None = dataclasses.field(default=None, repr=False)
    state: np.ndarray | None = dataclasses.field(default=None, repr=False)
    last_change: float = math.nan
    """|e| changed by this in the last refinement (nan: none was needed)."""


def family_state(name: str, v: float, c0: float = 0.0, *, tail_max: float = 1e-5,
                 max_modes: int = 256) -> FamilyState:
    """The converged state of family ``name`` at reduced volume ``v`` (see the module)."""
    branch = family_branch(name, c0)
    values = branch.column("reduced_volume")
    inside = np.flatnonzero((values[:-1] - v) * (values[1:] - v) <= 0.0)
    if inside.size:
        i = int(inside[0])
        near = i if abs(values[i] - v) <= abs(values[i + 1] - v) else i + 1
    else:  # beyond an end that is no fold or contact (a scene's range, a resolution limit)
        near = 0 if abs(values[0] - v) < abs(values[-1] - v) else len(values) - 1
        if branch.rows[near]["label"] in HARD_ENDS or abs(values[near] - v) > RANGE_EXTENSION:
            return FamilyState(name, v, False, _outside(name, branch, v))
    start, model, y = float(values[near]), branch.models[near], branch.states[near]
    solved = _SOLVED.setdefault((name, c0), [])
    closest = min(solved, key=lambda item: abs(item[0] - v), default=None)
    if closest is not None and abs(closest[0] - v) < abs(start - v):
        start, model, y = closest
    # at the start's modes: an under-resolved series still follows the branch, and is
    # refined once, at v (a refinement at every step costs tenfold on a closing hole)
    model, y, reached = continued(model, y, start, v)
    if reached != v:
        return FamilyState(name, v, False, f"Newton lost the {name} branch on the way from v = "
                                           f"{start:.6f} to {v:.6f}, at v = {reached:.6f} "
                                           f"(neck or hole radius {neck_radius(model, y):.3g})")
    change = math.nan
    while tail(model, y) > tail_max and model.settings.modes < max_modes:
        bigger, padded = refined(model, y, min(max_modes, math.ceil(1.5 * model.settings.modes)))
        result = bigger.solve(padded)
        if not result.converged:
            break
        change = abs(bigger.energy(result.state[:bigger.unknowns]) - model.energy(y[:model.unknowns]))
        model, y = bigger, result.state
    e = model.energy(y[:model.unknowns])
    error = 10.0 * tail(model, y) ** 2  # the documented truncation estimate
    if len(solved) < SOLVED_KEPT:
        solved.append((v, model, y))
    return FamilyState(name, v, True, "", e, error, model.morse_index(y), neck_radius(model, y),
                       model.settings.modes, model, y, change)


def _outside(name: str, branch: SharpBranch, v: float) -> str:
    rows = branch.rows
    first, last = rows[0], rows[-1]
    end = first if abs(first["reduced_volume"] - v) < abs(last["reduced_volume"] - v) else last
    label = end["label"] if end["label"] in HARD_ENDS else f"{end['label']}, extended by {RANGE_EXTENSION}"
    return (f"no sharp {name} at v = {v:.6f}: its branch ends at v = {end['reduced_volume']:.6f} "
            f"({label})")


def continued(model: SharpModel, y: np.ndarray, start: float, end: float, step: float = 0.005,
              shortest: float = 1e-6, refine_tail: float = math.inf, max_modes: int = 256):
    """Natural continuation of the solved state y of ``model`` in v from ``start`` to ``end``:
    steps halved on failure (down to ``shortest``) and grown after easy ones, each held to a
    small change of the shape (a jump to another branch is a failure); the series refined by
    1.5 where its tail exceeds ``refine_tail`` (none by default), up to ``max_modes``.
    Returns (model, state, the v reached): ``end`` unless a step collapsed."""
    v, h = start, step
    direction = 1.0 if end > start else -1.0
    model = model.with_parameters(v=start)
    while direction * (end - v) > 0.0:  # the last step lands on end exactly
        trial = end if direction * (end - v) <= h else v + direction * h
        quick = dataclasses.replace(model, v=trial, settings=dataclasses.replace(model.settings, max_newton=10))
        result = quick.solve(y)
        n = model.unknowns
        if result.converged and float(np.abs(result.state[:n] - y[:n]).max()) < 0.2:
            v, y, h = trial, result.state, min(4 * step, 1.5 * h)
            model = model.with_parameters(v=v)
            if tail(model, y) > refine_tail and model.settings.modes < max_modes:
                bigger, padded = refined(model, y, min(max_modes, math.ceil(1.5 * model.settings.modes)))
                again = bigger.solve(padded)
                if again.converged:
                    model, y = bigger, again.state
        else:
            h *= 0.5
            if h < shortest:
                break
    return model, y, v
