"""Drive conversion onboard each robot: desired ground velocity -> wheel speeds.

The robots emulate the virtual current with their own motion, as on the
paper's hardware: the desired ground velocity is eq. (kinematics)
``w = V (cos theta, sin theta) + u(x_hat, t)``, with the current ``u`` taken
at the robot's localized position (the world passes it in). ``w`` becomes a
unicycle command (v, omega) by the near-identity diffeomorphism (NID) and
then wheel speeds, saturated so that the curvature is kept, and ramped
within the wheel acceleration limit.

Heading controller, the NID: a point P at ``projection_distance`` l ahead
of the axle has the velocity ``v h + l omega h_perp``; setting it to ``w``
gives v = w . h, omega = w . h_perp / l, i.e. heading-error feedback
omega = (|w| / l) sin(e), v = |w| cos(e) with a gain that grows with the
speed asked for (heading matters in proportion to |w|). Chosen over
fixed-gain heading-error feedback with reversing because it has no
singularity at w = 0 (a robot holding station against the current stays
put instead of spinning toward a heading it cannot define), no forward /
reverse switch to chatter when w turns through 90 degrees from the heading
(it backs up, v < 0, while it turns round), and one parameter. Its cost:
the axle lags P by l (h(t) - h(0)), so it moves at w only once the heading
has settled (tan(e/2) decays as exp(-|w| t / l)), and where w turns at a
rate Omega the heading lags it by asin(Omega l / |w|), which drives the
axle sideways off the path w describes (measured: a tracker on the star
boundary drifted 0.1 m off it in 60 s). The drive therefore adds the turn
rate of w, estimated from its last two targets, to omega (a feedforward;
the tracker's drift fell to 0.014 m). l = 3 cm keeps the transients small
while the discrete loop stays stable (|w| dt / l < 1 at 0.3 m/s even when
steering by a 0.1 s-old fix).

Numbers: ``ground_velocity`` and ``DiffDrive`` take the team's arrays, poses (n, 3) as
(x, y, theta), velocities (n, 2), wheel speeds (n, 2) as (omega_L, omega_R) in rad/s, positive
forward; the steps between them are one robot's, in Python floats: the drive runs six times a
control period on a handful of robots, where numpy's fixed cost per call outweighs the
arithmetic on arrays of three (docs/performance.md "The arena loop, first round"). ``math``'s sin
and cos give numpy's values bit for bit; the direction of w and its speed come from numpy's
arctan2 and hypot on the team's arrays, as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robots.drive.msrv1 import MSRV1

__all__ = [
    "DriveGains",
    "DiffDrive",
    "ground_velocity",
    "unicycle_from_velocity",
    "wheels_from_unicycle",
    "unicycle_from_wheels",
    "saturate_wheels",
    "limit_wheel_accel",
    "integrate_unicycle",
]

Pair = tuple[float, float]
Pose = tuple[float, float, float]


def ground_velocity(speed, heading, current) -> np.ndarray:
    """Eq. (kinematics): w = V (cos theta, sin theta) + u, shape (..., 2).

    ``speed`` V and ``heading`` theta are the through-water command, shape
    (...); ``current`` u (..., 2) the virtual current at the localized position.
    """
    speed, heading = np.asarray(speed, dtype=float), np.asarray(heading, dtype=float)
    out = np.empty(np.broadcast(speed, heading).shape + (2,))
    out[..., 0], out[..., 1] = speed * np.cos(heading), speed * np.sin(heading)
    return out + current


def unicycle_from_velocity(w: Pair, theta: float, projection_distance: float) -> Pair:
    """NID heading controller: (v, omega) that move the point l ahead at ``w`` (wx, wy)."""
    wx, wy = w
    c, s = math.cos(theta), math.sin(theta)
    return wx * c + wy * s, (wy * c - wx * s) / projection_distance


def wheels_from_unicycle(v: float, omega: float, wheel_radius: float, track: float) -> Pair:
    """(omega_L, omega_R) = ((v - omega L/2) / r, (v + omega L/2) / r)."""
    half = 0.5 * track * omega
    return (v - half) / wheel_radius, (v + half) / wheel_radius


def unicycle_from_wheels(left: float, right: float, wheel_radius: float, track: float) -> Pair:
    """The inverse of ``wheels_from_unicycle``: (v, omega) of wheel speeds (omega_L, omega_R)."""
    return 0.5 * wheel_radius * (left + right), wheel_radius * (right - left) / track


def saturate_wheels(left: float, right: float, max_speed: float) -> Pair:
    """Scale a wheel pair by one factor so that neither exceeds ``max_speed``; a pair within it
    as it is.

    Scaling both wheels alike keeps the ratio omega / v, i.e. the curvature
    of the path; clipping each wheel would bend it.
    """
    if -max_speed <= left <= max_speed and -max_speed <= right <= max_speed:
        return left, right  # the common case, without a call
    factor = max_speed / max(abs(left), abs(right))
    return left * factor, right * factor


def limit_wheel_accel(target: Pair, current: Pair, max_accel: float, dt: float) -> Pair:
    """Move a wheel pair from ``current`` toward ``target`` by at most max_accel dt.

    The step is scaled as a pair, so that the wheels move along the straight
    line between the two commands (from rest, every intermediate command has
    the target's curvature).
    """
    (left, right), (now_left, now_right) = target, current
    step_left, step_right = saturate_wheels(left - now_left, right - now_right, max_accel * dt)
    return now_left + step_left, now_right + step_right


def integrate_unicycle(pose: Pose, v: float, omega: float, dt: float) -> Pose:
    """Exact unicycle motion over ``dt`` with (v, omega) held: pose (x, y, theta) -> the next.

    The chord of the arc has length v dt sinc(omega dt / 2) and the
    direction of the mid-arc heading.
    """
    x, y, theta = pose
    half = 0.5 * omega * dt
    mid = theta + half
    chord = v * dt * (math.sin(half) / half if half != 0 else 1.0)
    return x + chord * math.cos(mid), y + chord * math.sin(mid), theta + 2 * half


@dataclass(frozen=True)
class DriveGains:
    """Settings of the onboard drive.

    projection_distance: l of the NID (m); shorter turns faster but asks
    for larger omega (and so saturates sooner).
    dead_reckoning: between localizer fixes, steer with the heading
    integrated from the robot's own wheel commands (True) or hold the last
    fix (False).
    turn_feedforward: add the rate at which the direction of w turned
    between the last two targets to omega, so that the heading keeps up
    with a turning w instead of lagging it by asin(omega l / |w|); only
    where both targets are at least ``feedforward_min_speed`` (m/s), since
    the direction of a near-zero w is noise.
    """

    projection_distance: float = field(default=0.03, metadata={"gt": 0})
    dead_reckoning: bool = True
    turn_feedforward: bool = True
    feedforward_min_speed: float = field(default=0.02, metadata={"gt": 0})


class DiffDrive:
    """The stateful drive of ``n`` robots, one independent row per robot.

    Row i is robot i's onboard drive and reads and writes only row i; the
    rows are stacked as the team's arrays and stepped one robot at a time in
    floats (module docstring). State: the ground-velocity target and the
    rate at which its direction turns, the wheel speeds last commanded
    (acceleration limiting starts from them), and the odometry, the pose
    dead-reckoned from those commands since the last localizer fix.

    Per control period: ``localize`` (a fix), ``set_ground_velocity`` (the
    target w); then ``update`` at the drive rate until the next period.
    """

    def __init__(self, robot: MSRV1, gains: DriveGains | None = None, n: int = 1) -> None:
        if n < 1:
            raise ValueError(f"DiffDrive n = {n}: must be >= 1")
        self.robot = robot
        self.gains = gains if gains is not None else DriveGains()
        self.n = n
        self.reset(np.zeros((n, 3)))

    def reset(self, poses: np.ndarray) -> None:
        """Stand still at ``poses`` (n, 3) with no target."""
        self.wheels = np.zeros((self.n, 2))
        self.saturated = np.zeros(self.n, dtype=bool)
        self.target = np.zeros((self.n, 2))
        self.turn_rate = np.zeros(self.n)
        self._target_t: float | None = None
        self._steady, self._direction = [False] * self.n, [0.0] * self.n
        self.localize(poses)

    def localize(self, poses: np.ndarray) -> None:
        """Take a localizer fix (n, 3); odometry restarts from it."""
        poses = np.asarray(poses, dtype=float)
        if poses.shape != (self.n, 3):
            raise ValueError(f"poses of shape {poses.shape}: expected ({self.n}, 3)")
        self.fix = poses.copy()
        self.odometry = poses.copy()

    @property
    def heading(self) -> np.ndarray:
        """(n,) the heading the controller steers by."""
        return (self.odometry if self.gains.dead_reckoning else self.fix)[:, 2]

    def set_ground_velocity(self, t: float, w: np.ndarray) -> None:
        """The ground velocity (n, 2) to hold from time ``t`` on (eq. kinematics)."""
        w = np.array(w, dtype=float)
        if w.shape != (self.n, 2):
            raise ValueError(f"w of shape {w.shape}: expected ({self.n}, 2)")
        # the target's speed and direction, kept for the next target's turn rate
        steady = (np.hypot(w[:, 0], w[:, 1]) >= self.gains.feedforward_min_speed).tolist()
        direction = np.arctan2(w[:, 1], w[:, 0]).tolist()
        if self.gains.turn_feedforward and self._target_t is not None and t > self._target_t:
            dt = t - self._target_t
            self.turn_rate = np.array([
                ((now - before + math.pi) % (2 * math.pi) - math.pi) / dt if ok and was else 0.0
                for now, before, ok, was in zip(direction, self._direction, steady, self._steady,
                                                strict=True)])
        else:
            self.turn_rate = np.zeros(self.n)
        self.target, self._target_t = w, float(t)
        self._steady, self._direction = steady, direction

    def update(self, dt: float) -> np.ndarray:
        """Wheel speeds (n, 2) to hold for ``dt`` that move the robots at the target w.

        ``saturated`` (n,) tells which robots asked for more than the wheels give.
        """
        l, r, track = self.gains.projection_distance, self.robot.wheel_radius, self.robot.track
        targets = []
        for w, theta, rate in zip(self.target.tolist(), self.heading.tolist(),
                                  self.turn_rate.tolist(), strict=True):
            v, omega = unicycle_from_velocity(w, theta, l)
            targets.append(wheels_from_unicycle(v, omega + rate, r, track))
        return self._drive(targets, dt)

    def update_wheels(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Saturate and ramp wheel-speed targets (n, 2); dead-reckon; return the command."""
        return self._drive(np.asarray(target, dtype=float).tolist(), dt)

    def _drive(self, targets: list, dt: float) -> np.ndarray:
        """``update_wheels`` on the targets as one pair of floats per robot."""
        robot = self.robot
        limit, r, track, accel = (robot.max_wheel_speed, robot.wheel_radius, robot.track,
                                  robot.max_wheel_accel)
        above = limit * (1 + 1e-12)
        wheels, odometry, saturated = [], [], []
        for (left, right), current, pose in zip(targets, self.wheels.tolist(),
                                                self.odometry.tolist(), strict=True):
            # max(|left|, |right|) > above, without a call
            saturated.append(left > above or -left > above or right > above or -right > above)
            pair = limit_wheel_accel(saturate_wheels(left, right, limit), current, accel, dt)
            wheels.append(pair)
            odometry.append(integrate_unicycle(pose, *unicycle_from_wheels(*pair, r, track), dt))
        self.saturated = np.array(saturated)
        self.wheels = np.array(wheels)
        self.odometry = np.array(odometry)
        return self.wheels
