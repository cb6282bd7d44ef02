"""The truth kinds by name, and the truth of a run (docs/design.md "Registries").

A truth kind is one module (``testbed.groundtruth.truth``) plus one ``TRUTHS.register`` below;
one from another package registers its ``TruthSpec`` under the entry point group
``lcs_testbed.truths`` and is imported when a scenario's ``truth.kind`` names it.
"""

from __future__ import annotations

from collections import OrderedDict

from testbed.groundtruth import truth_analytic, truth_curve, truth_levelset, truth_pim, truth_ridge
from testbed.groundtruth.truth import AnalyticTruth, Truth, TruthContext, TruthSpec
from testbed.registry import Registry

__all__ = ["SHARED_TRUTHS", "TRUTHS", "build_truth"]

TRUTHS: Registry[TruthSpec] = Registry("truth kind", "lcs_testbed.truths", TruthSpec)
"""The truth kinds, by the name a scenario's ``truth.kind`` uses."""
TRUTHS.register(truth_analytic.SPEC)
TRUTHS.register(truth_pim.SPEC)
TRUTHS.register(truth_curve.SPEC)
TRUTHS.register(truth_levelset.SPEC)
TRUTHS.register(truth_ridge.SPEC)

SHARED_TRUTHS = 8
"""How many shared truths a process keeps (``build_truth``)."""

_shared: OrderedDict[str, Truth] = OrderedDict()


def build_truth(settings: AnalyticTruth, context: TruthContext) -> Truth:
    """The truth of kind ``settings.kind`` for ``context``.

    A shared kind's truth (``pim``, ``ftle-ridge``: seconds of work) is built once per process
    for the same inputs and shared, read only, by every run that needs it: the seeds, trackers
    and sweep points of one case (docs/design.md "What is compiled, what is batched"). Its
    inputs are the flow's (``context.inputs``), the truth's settings, the start point, the
    duration and d_min; the last ``SHARED_TRUTHS`` are kept."""
    spec = TRUTHS.get(settings.kind)
    if not spec.shared:
        return spec.build(settings, context)
    key = repr((context.inputs, settings, context.start, context.duration, context.d_min))
    if key in _shared:
        _shared.move_to_end(key)
        return _shared[key]
    truth = _shared[key] = spec.build(settings, context)
    for array in (truth.times, truth.points):  # shared: no run may change it for the others
        array.flags.writeable = False
    while len(_shared) > SHARED_TRUTHS:
        _shared.popitem(last=False)
    return truth
