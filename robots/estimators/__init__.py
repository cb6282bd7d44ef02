"""Onboard estimators: IDW interpolation, the low-pass boundary estimate, the sample buffer, the
local affine flow model, the kick meter, the gradient-normal zero and the local PIM split point
(docs/paper-readings.md P5, P7; docs/trackers.md)."""
