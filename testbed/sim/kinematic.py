"""The paper's kinematic model, eq. (kinematics), for a whole team at once, or for the robots
of many independent runs together (``advance_together``, the batch engine's physics).

x_i' = V_i (cos theta_i, sin theta_i) + u(x_i, t) + sigma dW_i: the commands
are held over each control period; the drift is integrated by fixed-step RK4
(``testbed.flows.steppers``: the robots' through-water velocity joins the flow's at each stage)
and the environmental noise added by Euler-Maruyama (docs/paper-readings.md P9).
Every robot is integrated on its own with its own flow parameters, so a run advanced in a
batch is bit for bit the run advanced alone.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from testbed.flows.base import Flow
from testbed.flows.compiled import cached_jit
from testbed.flows.steppers import rk4_held_step, rk4_sum_numpy
from testbed.sim.base import Simulator
from testbed.sim.faults import EpisodeTracker, Grounding, all_inside
from testbed.sim.settings import KinematicSettings, substeps

__all__ = ["KinematicSimulator", "advance_together", "batch_key"]


@functools.cache
def _integrator(kernel):
    """RK4 steps (``rk4_held_step``, each robot's through-water velocity ``vel`` (N, 2) held)
    plus Euler-Maruyama increments ``dw`` (n_sub, N, 2), in place, compiled
    once per process for ``kernel``; robot i reads its flow's parameters from row i of
    ``p`` (N, P). Closing over the kernel spares numba the typing of a function argument
    at every call (a fifth of the loop's time); cached on disk (``cached_jit``)."""

    def integrate(p, xy, vel, t, h, dw):
        n_sub, n_robots = dw.shape[0], xy.shape[0]
        for k in range(n_sub):
            tk = t + k * h
            for i in range(n_robots):
                x, y = rk4_held_step(kernel, p[i], tk, xy[i, 0], xy[i, 1], h, vel[i, 0],
                                     vel[i, 1])
                xy[i, 0] = x + dw[k, i, 0]
                xy[i, 1] = y + dw[k, i, 1]

    return cached_jit(integrate)


def _integrate_numpy(flow: Flow, xy, vel, t, h, dw):
    """The same scheme as ``_integrator`` for flows without a kernel, over the robots' velocity
    through the water composed with the flow's."""

    def velocity(time, points):
        return flow.velocity(time, points) + vel

    for k in range(dw.shape[0]):
        xy += h * rk4_sum_numpy(velocity, t + k * h, xy, h) / 6.0 + dw[k]


@dataclass
class KinematicSimulator(Simulator):
    """Point robots of eq. (kinematics); the heading is the commanded theta, the drift
    integrated by RK4 in steps of ``settings.rk4_step`` (``[kinematic]``), a whole number of
    them per ``control_period``.

    environmental_sigma: the noise intensity sigma (units / sqrt(time)) of
    the white noise eta of eq. (doubleGyre), sigma = sqrt(2 I). A robot whose
    flow has no value during a period (a no-go cell) runs aground: it is held
    where the period began, for the rest of the run (``testbed.sim.faults.Grounding``).
    A robot outside the flow's domain is a ``left_domain`` fault naming the domain.
    """

    flow: Flow
    settings: KinematicSettings
    control_period: float
    environmental_sigma: float
    rng: np.random.Generator
    use_compiled: bool = True
    _xy: np.ndarray = field(init=False, repr=False)
    _heading: np.ndarray = field(init=False, repr=False)
    _t0: float = field(init=False, default=0.0)
    _steps: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self._n_sub = substeps(self.control_period, self.settings.rk4_step)
        self._noise_scale = self.environmental_sigma * np.sqrt(self.settings.rk4_step)
        self._compiled = self.flow.compiled() if self.use_compiled else None
        self._advanced: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, poses: np.ndarray, t0: float) -> None:
        poses = np.asarray(poses, dtype=float)
        self._xy = poses[:, :2].copy()
        self._heading = poses[:, 2].copy()
        self._t0, self._steps = float(t0), 0
        self._grounding = Grounding(len(self._xy))
        self._episodes = EpisodeTracker(len(self._xy))
        self._held = self._xy.copy()  # where each robot began the period
        self._clear = True  # no robot aground, none outside the domain
        self._advanced = None
        self._no_noise = np.zeros((self._n_sub, len(self._xy), 2))
        if self._compiled is not None:  # each robot's row of flow parameters
            self._rows = np.repeat(self._compiled.params[None], len(self._xy), axis=0)
        self.faults.clear()

    def _drift_and_noise(self, speed: np.ndarray, heading: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """The through-water velocities (N, 2) held this period and the period's noise
        increments (n_sub, N, 2), drawn from this run's own stream."""
        vel = np.empty((len(speed), 2))
        np.multiply(speed, np.cos(heading), out=vel[:, 0])
        np.multiply(speed, np.sin(heading), out=vel[:, 1])
        if self.environmental_sigma > 0:
            return vel, self._noise_scale * self.rng.standard_normal(self._no_noise.shape)
        return vel, self._no_noise

    def step(self, speed: np.ndarray, heading: np.ndarray, localized: np.ndarray) -> None:
        if self._advanced is not None:  # ``advance_together`` integrated this period
            if self._advanced[0] is not speed or self._advanced[1] is not heading:
                raise ValueError("step: the commands differ from those advanced together")
            self._advanced = None
        else:
            vel, dw = self._drift_and_noise(speed, heading)
            if self._compiled is not None:
                _integrator(self._compiled.kernel)(self._rows, self._xy, vel, self.t,
                                                   self.settings.rk4_step, dw)
            else:
                _integrate_numpy(self.flow, self._xy, vel, self.t, self.settings.rk4_step,
                                 dw)
        self._heading = np.asarray(heading, dtype=float).copy()
        self._steps += 1
        box = self.flow.domain  # for gridded data, the grid's span
        if not (self._clear and all_inside(box, self._xy)):  # else nothing to record
            self._check(speed, heading, box)
        self._held = self._xy.copy()

    def _check(self, speed: np.ndarray, heading: np.ndarray, box) -> None:
        """Ground the robots that met no value this period, record the onsets of leaving the
        domain."""
        # a NaN position from finite commands: the flow had no value on the way
        no_value = ~np.isfinite(self._xy).all(axis=-1) & np.isfinite(speed) & np.isfinite(heading)
        self.faults += self._grounding.observe(self.t, no_value, self._held)
        stopped = self._grounding.stopped
        self._xy[stopped] = self._held[stopped]

        def outside(i: int) -> str:
            return (f"at ({self._xy[i, 0]:.6g}, {self._xy[i, 1]:.6g}), outside the flow's domain "
                    f"[{box.xmin:.6g}, {box.xmax:.6g}] x [{box.ymin:.6g}, {box.ymax:.6g}]")

        left = ~box.contains(self._xy)
        self.faults += self._episodes.observe(self.t, "left_domain", left, outside)
        self._clear = not (stopped.any() or left.any())

    @property
    def t(self) -> float:
        # counted in whole periods so that long runs do not accumulate rounding
        return self._t0 + self._steps * self.control_period

    def poses(self) -> np.ndarray:
        return np.column_stack([self._xy, self._heading])


def batch_key(sim: Simulator) -> tuple | None:
    """What simulators must share to be advanced together (the compiled kernel, the time
    now, the substeps and their length), or None for one that can only advance alone."""
    if not isinstance(sim, KinematicSimulator) or sim._compiled is None:
        return None
    return (sim._compiled.kernel, len(sim._compiled.params), sim.t, sim._n_sub,
            sim.settings.rk4_step)


def advance_together(sims: Sequence[KinematicSimulator],
                     commands: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
    """Integrate one period of every simulator in ``sims`` (all of one ``batch_key``) holding
    ``commands`` (speed, heading) in one compiled call; each simulator's ``step`` with the same
    arrays then completes its period. Each draws its noise from its own stream, as alone."""
    first = sims[0]
    drawn = [sim._drift_and_noise(speed, heading)
             for sim, (speed, heading) in zip(sims, commands, strict=True)]
    xy = np.concatenate([sim._xy for sim in sims])
    vel = np.concatenate([vel for vel, _ in drawn])
    dw = np.concatenate([dw for _, dw in drawn], axis=1)
    rows = np.concatenate([sim._rows for sim in sims])
    _integrator(first._compiled.kernel)(rows, xy, vel, first.t, first.settings.rk4_step, dw)
    start = 0
    for sim, command in zip(sims, commands, strict=True):
        n = len(sim._xy)
        sim._xy[:] = xy[start:start + n]
        sim._advanced = command
        start += n
