"""The continuation methods: values that plug into the one loop of ``pseudo_arclength``.

The loop (predict, correct, adapt the step, detect and locate special points, record) is
the same for every method; a method says only how a step of length s predicts and which
row closes the corrector's bordered system, as in BifurcationKit.jl (``Natural``,
``PseudoArclength``):

- ``PseudoArclength``: s is arclength in the scaled norm; the predictor is x + s t and the
  row <t, x - predicted> = 0 lets the corrector go round folds.
- ``Natural``: s is a step in the parameter; the predictor is the tangent's, scaled so that
  p moves by exactly s, and the row (0, 0, 1) holds p there: Newton at a fixed parameter,
  the classical natural continuation. It cannot pass a fold: where the tangent turns
  parallel to the parameter (|t_p| small) its predictor leaves the corrector's reach, the
  step shrinks to ``step_min`` and the path ends there; a stable path that ends so is
  where a vesicle jumps (``SpecialPoints._jump``).

The loop's step control, special points, labels, jumps, files and resume are the same for
both; the corrector's tangent, inertia and multipliers too. docs/continuation-engine.md.
"""

from __future__ import annotations

import math

import numpy as np

from vesicle.continuation import algebra as al


class PseudoArclength:
    """Steps of arclength s along the branch's tangent, through folds."""

    name = "arclength"
    passes_folds = True

    def __init__(self, settings):
        self.first = settings.arclength_step
        self.smallest = settings.arclength_step_min
        self.largest = settings.arclength_step_max
        self.parameter_step_max = settings.step_max

    def predict(self, point: al.BranchPoint, s: float, order: int):
        return al.predict(point, s, order)

    def row(self, point: al.BranchPoint, norm: al.ArclengthNorm):
        return norm.row(point.tangent)

    def length(self, point: al.BranchPoint, s: float) -> float:
        """The arclength a step of ``s`` from ``point`` goes."""
        return s

    def largest_step(self, point: al.BranchPoint) -> float:
        """arclength_step_max, and step_max in the parameter."""
        t_p = abs(point.tangent.p)
        return min(self.largest, self.parameter_step_max / t_p if t_p > 0 else math.inf)


class Natural:
    """Steps of s in the parameter, each corrected at that fixed parameter."""

    name = "natural"
    passes_folds = False

    def __init__(self, settings):
        self.first = settings.step
        self.smallest = settings.step_min
        self.largest = settings.step_max
        # the farthest a predictor may reach along the tangent (in arclength): further, the
        # branch turns within the step (a fold) and Newton would only burn factorisations
        self.reach = settings.arclength_step_max

    def predict(self, point: al.BranchPoint, s: float, order: int):
        """The tangent predictor that moves p by s (None where it would reach beyond
        ``reach``: at a fold no step in the parameter leads on along the branch)."""
        sigma = self.length(point, s)
        if not sigma <= self.reach:
            return None
        return al.predict(point, sigma, 1)

    def row(self, point: al.BranchPoint, norm: al.ArclengthNorm):
        return np.zeros_like(norm.weights), np.zeros_like(norm.multipliers), 1.0

    def length(self, point: al.BranchPoint, s: float) -> float:
        t_p = abs(point.tangent.p)
        return s / t_p if t_p > 0 else math.inf

    def largest_step(self, point: al.BranchPoint) -> float:
        return self.largest


def method_for(scene):
    """The method value of a scene that the one loop runs (``Scene.kkt_path``)."""
    cs = scene.continuation
    return PseudoArclength(cs) if cs.method == "arclength" else Natural(cs)
