"""The backends by name (docs/design.md "Registries"): the simulator a scenario's ``backend``
chooses, the table of its settings and what it can do. A backend from another package
registers its ``BackendSpec`` under the entry point group ``lcs_testbed.backends``. Nothing
here imports a simulator: a backend's builder does, when a scenario runs it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from testbed.errors import InputError
from testbed.flows.base import Flow
from testbed.registry import Registry, Spec
from testbed.sim.base import Simulator
from testbed.sim.settings import ArenaSettings, KinematicSettings

__all__ = ["BACKENDS", "BackendSpec"]


@dataclass(frozen=True)
class BackendSpec(Spec):
    """A backend: ``build(settings, flow, n_robots, control_period, environmental, rng)`` makes
    its simulator (``environmental``: the noise intensity; bad input: an ``InputError`` of the
    key to blame, docs/design.md "Errors"); ``table``: the scenario table of its ``settings``
    (read into ``Scenario.backend_settings``), whose ``period_problem(control_period)`` says,
    at load, what in them does not fit the control period (``testbed.sim.settings``).
    Capabilities:
    ``bodies``, the robots are bodies in the arena (a start must clear its walls and the other
    robots; the arena's cameras can film them); ``batches``, its runs can go in lockstep
    (``testbed.run.batch``); ``environmental_noise``, it moves the robots by the
    ``noise.environmental`` noise."""

    build: Callable[..., Simulator]
    table: str = ""
    bodies: bool = False
    batches: bool = False
    environmental_noise: bool = False


def _kinematic(settings: KinematicSettings, flow: Flow, n_robots: int, control_period: float,
               environmental: float, rng: np.random.Generator) -> Simulator:
    from testbed.sim.kinematic import KinematicSimulator

    return KinematicSimulator(flow, settings, control_period=control_period,
                              environmental_sigma=environmental, rng=rng)


def _pybullet(settings: ArenaSettings, flow: Flow, n_robots: int, control_period: float,
              environmental: float, rng: np.random.Generator) -> Simulator:
    from testbed.sim.pybullet_sim import PyBulletSimulator  # pybullet only when asked for

    try:
        return PyBulletSimulator(flow, n_robots, settings, control_period=control_period)
    except InputError:
        raise
    except ValueError as err:
        raise InputError(str(err), table="arena") from None


BACKENDS: Registry[BackendSpec] = Registry("backend", "lcs_testbed.backends", BackendSpec)
"""The backends, by the name a scenario's ``backend`` uses."""
BACKENDS.register(BackendSpec("kinematic", KinematicSettings, _kinematic, table="kinematic",
                              batches=True, environmental_noise=True))
BACKENDS.register(BackendSpec("pybullet", ArenaSettings, _pybullet, table="arena",
                              bodies=True))
