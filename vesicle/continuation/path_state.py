"""What an arclength path stores to go on exactly: the driver's state (``PathState``, JSON
with every path point and checkpoint event), where a file resumes (``restart_point``), and
the stored tangents (the u part, one slot per constraint's multiplier, the parameter).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field

import numpy as np

from vesicle.continuation import algebra as al

PATH_KINDS = ("start", "step", "end")
"""Kinds of the points on a path; special (LP, BP) and landing points lie between them."""


@dataclass
class PathState:
    """Where the driver is, stored (JSON) with every path point and checkpoint event."""

    leg: int = 0
    phase: str = "main"        # main: the leg's own branch; landing: a jump's landing branch
    s: float | None = None     # the next arclength step (None: the leg's first)
    branch: int = 0            # branch number of the path followed
    branches: int = 0          # branch numbers given so far
    labels: int = 0            # labels given so far
    queue: list = field(default_factory=list)  # landing rows still to follow in this leg
    physical: int = -1         # row where the vesicle is: the last landing branch's end
    origin: int = -1           # first row of this path (a closed branch returns to it)
    arclength: float = 0.0     # along this path
    main_end: int = -1         # where the leg's main path ended
    main_stop: str = ""        # and why
    pending: list | None = None  # [row, step]: the Morse index changed between that row
    # and the next; a branch point is located once the step after confirms the change
    z_centre: float | None = None
    box: list | None = None    # domain.auto: [m, j0, n] of the box in the frame (None: all)

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> PathState:
        data = json.loads(text) if text else {}
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


def restart_point(branch) -> dict | None:
    """Where an arclength run resumes: the latest state stored, with a path point's
    (start, step, end) or with a checkpoint event; the points after it are recomputed.
    Returns {"keep", "row", "state", "finished"} or None for a file without points."""
    kinds = list(branch.points["kind"])
    latest = None
    for row, kind in enumerate(kinds):
        if kind in PATH_KINDS:
            latest = (row + 1, row, branch.points["state"][row])
    if latest is None:
        return None
    for point, state in zip(branch.events["point"], branch.events["state"], strict=True):
        if state and int(point) >= latest[1] and int(point) < latest[0]:
            latest = (latest[0], int(point), state)
    finished = "finished" in list(branch.events["kind"])
    return {"keep": latest[0], "row": latest[1], "state": latest[2], "finished": finished}


MULTIPLIER_SLOTS = {"volume": 0, "area": 1, "centre": 2}
"""Where each constraint's multiplier sits in a stored tangent (NaN where a system has none:
a free area, no centre constraint)."""


def tangent_row(point: al.BranchPoint) -> np.ndarray:
    """The tangent as stored: u part, three multiplier slots (NaN unused), the parameter."""
    t = point.tangent
    lam = np.full(3, np.nan)
    lam[[MULTIPLIER_SLOTS[name] for name in point.system.names]] = t.lam
    return np.concatenate([t.u.ravel(), lam, [t.p]])


def direction_of(row: np.ndarray, system) -> al.Direction:
    """A stored tangent as a direction of ``system`` (its multipliers by name)."""
    slots = [system.size + MULTIPLIER_SLOTS[name] for name in system.names]
    return al.Direction(np.array(row[: system.size]), np.array(row[slots]), float(row[-1]))


TANGENT_SLOTS = 4
"""Per stored tangent, after the u part: three multiplier slots and the parameter."""


def tangent_size(grid) -> int:
    """The length of a stored tangent on ``grid``."""
    return grid.size + TANGENT_SLOTS
