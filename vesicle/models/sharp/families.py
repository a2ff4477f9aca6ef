"""The sharp families of the shipped scenes (prolate, oblate, stomatocyte, torus) and the
converged state of one of them at a given reduced volume: the reference a phase-field point's
sharp estimates are measured against (benchmarks/bench_sharp_bridge.py), and the lines of the
(v, e) landscape (benchmarks/sharp_landscape.py).

``family_state(name, v)`` starts from the branch point of ``sharp-NAME`` nearest to v inside
a bracket of the branch (its v runs monotonically between the ends the scene found: a fold, a
limit shape, the poles' contact), continues in v to it by natural steps, refines the series
until its tail is below ``tail_max``, and reports e with the change of e on 1.5 times the
modes as its error. Outside the branch's range it says why there is no state: the branch
ends there (its label and the v of the end).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from vesicle.models.sharp.branch import ENDS, SharpBranch, refined
from vesicle.models.sharp.errors import SharpModelError
from vesicle.models.sharp.model import SharpModel
from vesicle.models.sharp.shape import neck_radius, tail

FAMILIES = ("prolate", "oblate", "stomatocyte", "torus")
"""The families of the shipped scenes ``sharp-NAME`` (c0 = 0)."""
RANGE_EXTENSION = 0.05
"""How far in v past an end of a scene's range (not a fold, limit or contact) a state is
continued (the scenes start at v = 0.98; a phase-field point may lie nearer the sphere)."""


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
    """|e(1.5 modes) - e(modes)|: what the series' truncation leaves."""
    morse_index: int = -1
    neck_radius: float = math.nan
    modes: int = 0
    model: SharpModel | None = dataclasses.field(default=None, repr=False)
    state: np.ndarray | None = dataclasses.field(default=None, repr=False)


def family_state(name: str, v: float, c0: float = 0.0, *, tail_max: float = 1e-7,
                 max_modes: int = 256) -> FamilyState:
    """The converged state of family ``name`` at reduced volume ``v`` (see the module)."""
    branch = family_branch(name, c0)
    values = branch.column("reduced_volume")
    inside = np.flatnonzero((values[:-1] - v) * (values[1:] - v) <= 0.0)
    if inside.size:
        i = int(inside[0])
        near = i if abs(values[i] - v) <= abs(values[i + 1] - v) else i + 1
    else:  # beyond an end that is only the scene's range (no fold, limit or contact): go on
        near = 0 if abs(values[0] - v) < abs(values[-1] - v) else len(values) - 1
        if branch.rows[near]["label"] in ENDS or abs(values[near] - v) > RANGE_EXTENSION:
            return FamilyState(name, v, False, _outside(name, branch, v))
    model, y = branch.models[near], branch.states[near]
    y = continued(model, y, float(values[near]), v)
    if y is None:
        return FamilyState(name, v, False, f"Newton lost the {name} branch on the way from "
                                           f"v = {values[near]:.6f} to {v:.6f}")
    model = model.with_parameters(v=v)
    while tail(model, y) > tail_max and model.settings.modes < max_modes:
        bigger, padded = refined(model, y, min(max_modes, math.ceil(1.5 * model.settings.modes)))
        result = bigger.solve(padded)
        if not result.converged:
            break
        model, y = bigger, result.state
    e = model.energy(y[:model.unknowns])
    finer, padded = refined(model, y, math.ceil(1.5 * model.settings.modes))
    check = finer.solve(padded)
    error = abs(finer.energy(check.state[:finer.unknowns]) - e) if check.converged else math.inf
    return FamilyState(name, v, True, "", e, error, model.morse_index(y), neck_radius(model, y),
                       model.settings.modes, model, y)


def _outside(name: str, branch: SharpBranch, v: float) -> str:
    rows = branch.rows
    first, last = rows[0], rows[-1]
    end = first if abs(first["reduced_volume"] - v) < abs(last["reduced_volume"] - v) else last
    label = end["label"] if end["label"] in ENDS else f"the scene's range, extended by {RANGE_EXTENSION}"
    return (f"no sharp {name} at v = {v:.6f}: its branch ends at v = {end['reduced_volume']:.6f} "
            f"({label})")


def continued(model: SharpModel, y: np.ndarray, start: float, end: float, step: float = 0.005,
              shortest: float = 1e-6):
    """Natural continuation of the solved state y of ``model`` in v from ``start`` to ``end``:
    steps halved on failure (down to ``shortest``) and grown after easy ones, each held to a
    small change of the shape (a jump to another branch is a failure). The state at ``end``,
    or None."""
    v, h = start, step
    direction = 1.0 if end > start else -1.0
    quick = dataclasses.replace(model, settings=dataclasses.replace(model.settings, max_newton=10))
    n = model.unknowns
    while direction * (end - v) > 1e-15:
        trial = end if direction * (end - v) <= h else v + direction * h
        result = quick.with_parameters(v=trial).solve(y)
        if result.converged and float(np.abs(result.state[:n] - y[:n]).max()) < 0.2:
            v, y, h = trial, result.state, min(4 * step, 1.5 * h)
        else:
            h *= 0.5
            if h < shortest:
                return None
    return y
