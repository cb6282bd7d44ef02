"""The flow probe: each robot's measurement of the current where it truly is."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from testbed.flows.base import CompiledFlow, Flow
from testbed.flows.compiled import cached_jit

__all__ = ["FlowProbe", "kernel_sampler"]


@functools.cache
def kernel_sampler(kernel):
    """``sample(p, t, xy)``: the kernel at each of N points (N, 2), compiled once per process
    for ``kernel``; ``Flow.velocity`` of the analytic flows at a fraction of its per-call cost
    on a handful of points, bit for bit but where numpy's AVX-512 routines round a
    transcendental function otherwise than the compiled scalar one (the star flow: 159 of 2000
    random points differ by at most 3.2e-16 m/s; none without them); cached on disk
    (``cached_jit``)."""

    def sample(p, t, xy):
        out = np.empty_like(xy)
        for i in range(xy.shape[0]):
            out[i, 0], out[i, 1] = kernel(t, xy[i, 0], xy[i, 1], p)
        return out

    return cached_jit(sample)


@dataclass
class FlowProbe:
    """Measured velocity u(x_i, t) + measurement noise (docs/paper-readings.md P9).

    sigma is the intensity (units / sqrt(time)) of a white noise averaged over
    one sampling period, so each sample's standard deviation is
    sigma / sqrt(period): the same white noise eta as the environmental one,
    seen by the probe instead of felt by the body.
    """

    flow: Flow
    sigma: float
    period: float
    rng: np.random.Generator
    _compiled: CompiledFlow | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # a handful of robots per call: the compiled kernel beats numpy's per-call overhead
        self._compiled = self.flow.compiled()

    def prepare(self) -> None:
        """Compile (or load) the flow's kernel now, not at the first measurement: a node on the
        wall clock (the base station, docs/hardware.md "The base station") must not stall a
        second on its first pose. Draws no noise."""
        if self._compiled is not None:
            kernel_sampler(self._compiled.kernel)(self._compiled.params, 0.0, np.zeros((1, 2)))

    def measure(self, t: float, xy: np.ndarray) -> np.ndarray:
        """(N, 2) measured velocities at the true positions ``xy`` (N, 2)."""
        if self._compiled is not None:
            uv = kernel_sampler(self._compiled.kernel)(self._compiled.params, float(t),
                                                 np.ascontiguousarray(xy, dtype=float))
        else:
            uv = self.flow.velocity(t, xy)
        if self.sigma > 0:
            uv = uv + self.sigma / np.sqrt(self.period) * self.rng.standard_normal(uv.shape)
        return uv
