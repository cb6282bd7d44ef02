"""Settings of the two simulators: the ``[kinematic]`` and ``[arena]`` scenario tables.

Light on purpose (no pybullet import), so that a scenario is validated without loading a physics
engine (docs/design.md "Settings").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["KinematicSettings", "ArenaSettings", "MAX_STEPS_PER_PERIOD", "substeps"]

MAX_STEPS_PER_PERIOD = 100
"""The most simulator steps in one control period (RK4 steps, or physics steps in the arena):
each costs every robot of a run, and the shipped scenarios take 5 (kinematic) to 24 (arena)."""


def substeps(period: float, step: float) -> int:
    """The integer number of ``step`` in one ``period``, or ValueError."""
    n = round(period / step)
    if n < 1 or abs(n * step - period) > 1e-9 * period:
        raise ValueError(f"{period:g} is not a whole multiple of {step:g}")
    return n


def _steps_problem(divisions: list[tuple[str, float, float]], key: str,
                   steps: Callable[[], int]) -> tuple[str, str] | None:
    """(key, problem) where a (key, period, step) of ``divisions`` is not whole steps, or the
    ``steps()`` of one control period are more than ``MAX_STEPS_PER_PERIOD``, else None."""
    for division, period, step in divisions:
        try:
            substeps(period, step)
        except ValueError as err:
            return division, f"must give whole steps: {err}"
    count = steps()
    if count > MAX_STEPS_PER_PERIOD:
        return key, (f"must give at most {MAX_STEPS_PER_PERIOD} steps per control period, got "
                     f"{count}")
    return None


@dataclass(frozen=True)
class KinematicSettings:
    """``rk4_step``: the fixed RK4 step of the kinematic integrator, in flow time units."""

    rk4_step: float = field(default=0.02, metadata={"gt": 0})

    def period_problem(self, control_period: float) -> tuple[str, str] | None:
        """(key, problem) where the control period is not a whole number of RK4 steps, or more
        than ``MAX_STEPS_PER_PERIOD`` of them, else None."""
        return _steps_problem([("rk4_step", control_period, self.rk4_step)], "rk4_step",
                              lambda: substeps(control_period, self.rk4_step))


@dataclass(frozen=True)
class ArenaSettings:
    """The PyBullet arena's rates: ``physics_rate`` and ``drive_rate`` (Hz; the control period
    must be a whole number of drive updates, a drive update a whole number of physics steps),
    ``solver_iterations`` of PyBullet's constraint solver, and ``gui`` (a window, for a person
    watching; off in every shipped scenario)."""

    physics_rate: float = field(default=240.0, metadata={"gt": 0})
    drive_rate: float = field(default=60.0, metadata={"gt": 0})
    solver_iterations: int = field(default=10, metadata={"ge": 1})
    gui: bool = False

    def period_problem(self, control_period: float) -> tuple[str, str] | None:
        """(key, problem) where a drive update is not a whole number of physics steps, the
        control period not a whole number of drive updates, or more than
        ``MAX_STEPS_PER_PERIOD`` physics steps, else None."""
        return _steps_problem([("drive_rate", 1 / self.drive_rate, 1 / self.physics_rate),
                               ("drive_rate", control_period, 1 / self.drive_rate)],
                              "physics_rate", lambda: round(control_period * self.physics_rate))
