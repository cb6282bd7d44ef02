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

Arrays: poses (..., 3) as (x, y, theta), velocities (..., 2), wheel speeds
(..., 2) as (omega_L, omega_R) in rad/s, positive forward.
"""

from __future__ import annotations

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


def _columns(*cols) -> np.ndarray:
    """Stack equal-shaped arrays (...) into (..., k); cheaper than np.stack on tiny arrays."""
    out = np.empty(np.broadcast(*cols).shape + (len(cols),))
    for k, col in enumerate(cols):
        out[..., k] = col
    return out


def _peak(pairs: np.ndarray) -> np.ndarray:
    """max(|a|, |b|) of pairs (..., 2), shape (...)."""
    return np.maximum.reduce(np.abs(pairs), axis=-1)


_SIGNS = np.array([-1.0, 1.0])
"""(left, right): x - y is x + (-1) y exactly, so one broadcast gives both wheels."""


def _scale_down(pairs: np.ndarray, peak: np.ndarray, limit: float) -> np.ndarray:
    """Pairs (..., 2) scaled by one factor each so that their ``peak`` is at most ``limit``;
    ``pairs`` themselves where no peak is above it (every factor is then 1.0 exactly)."""
    if peak.max(initial=0.0) <= limit:
        return pairs
    return pairs * np.minimum(1.0, limit / np.maximum(peak, 1e-300))[..., None]


def ground_velocity(speed, heading, current) -> np.ndarray:
    """Eq. (kinematics): w = V (cos theta, sin theta) + u, shape (..., 2).

    ``speed`` V and ``heading`` theta are the through-water command, shape
    (...); ``current`` u (..., 2) the virtual current at the localized position.
    """
    speed, heading = np.asarray(speed, dtype=float), np.asarray(heading, dtype=float)
    return _columns(speed * np.cos(heading), speed * np.sin(heading)) + current


def unicycle_from_velocity(w, theta, projection_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """NID heading controller: (v, omega) that move the point l ahead at ``w`` (..., 2)."""
    w = np.asarray(w, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    v = w[..., 0] * c + w[..., 1] * s
    omega = (w[..., 1] * c - w[..., 0] * s) / projection_distance
    return v, omega


def wheels_from_unicycle(v, omega, wheel_radius: float, track: float) -> np.ndarray:
    """(omega_L, omega_R) = ((v - omega L/2) / r, (v + omega L/2) / r), shape (..., 2)."""
    v, omega = np.asarray(v, dtype=float), np.asarray(omega, dtype=float)
    half = 0.5 * track * omega
    return (v[..., None] + half[..., None] * _SIGNS) / wheel_radius


def unicycle_from_wheels(
    wheels, wheel_radius: float, track: float
) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of ``wheels_from_unicycle``: (v, omega) of wheel speeds (..., 2)."""
    wheels = np.asarray(wheels, dtype=float)
    left, right = wheels[..., 0], wheels[..., 1]
    return 0.5 * wheel_radius * (left + right), wheel_radius * (right - left) / track


def saturate_wheels(wheels, max_speed: float) -> np.ndarray:
    """Scale each wheel pair (..., 2) by one factor so that neither exceeds ``max_speed``.

    Scaling both wheels alike keeps the ratio omega / v, i.e. the curvature
    of the path; clipping each wheel would bend it.
    """
    wheels = np.array(wheels, dtype=float)
    return _scale_down(wheels, _peak(wheels), max_speed)


def limit_wheel_accel(target, current, max_accel: float, dt: float) -> np.ndarray:
    """Move wheel speeds (..., 2) from ``current`` toward ``target`` by at most max_accel dt.

    The step is scaled as a pair, so that the wheels move along the straight
    line between the two commands (from rest, every intermediate command has
    the target's curvature).
    """
    target, current = np.asarray(target, dtype=float), np.asarray(current, dtype=float)
    delta = target - current
    return current + _scale_down(delta, _peak(delta), max_accel * dt)


def integrate_unicycle(pose, v, omega, dt: float) -> np.ndarray:
    """Exact unicycle motion over ``dt`` with (v, omega) held: pose (..., 3) -> (..., 3).

    The chord of the arc has length v dt sinc(omega dt / 2) and the
    direction of the mid-arc heading.
    """
    pose = np.asarray(pose, dtype=float)
    v, omega = np.asarray(v, dtype=float), np.asarray(omega, dtype=float)
    half = 0.5 * omega * dt
    mid = pose[..., 2] + half
    sinc = np.divide(np.sin(half), half, out=np.ones(np.shape(half)), where=half != 0)
    chord = v * dt * sinc
    x = pose[..., 0] + chord * np.cos(mid)
    y = pose[..., 1] + chord * np.sin(mid)
    return _columns(x, y, pose[..., 2] + 2 * half)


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
    rows are stacked so that an update of the whole team costs the numpy
    calls of one robot. State: the ground-velocity target and the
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
        self._steady, self._direction = np.zeros(self.n, dtype=bool), np.zeros(self.n)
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
        steady = np.hypot(*w.T) >= self.gains.feedforward_min_speed
        direction = np.arctan2(w[:, 1], w[:, 0])
        if self.gains.turn_feedforward and self._target_t is not None and t > self._target_t:
            turned = direction - self._direction
            rate = ((turned + np.pi) % (2 * np.pi) - np.pi) / (t - self._target_t)
            self.turn_rate = np.where(steady & self._steady, rate, 0.0)
        else:
            self.turn_rate = np.zeros(self.n)
        self.target, self._target_t = w, float(t)
        self._steady, self._direction = steady, direction

    def update(self, dt: float) -> np.ndarray:
        """Wheel speeds (n, 2) to hold for ``dt`` that move the robots at the target w.

        ``saturated`` (n,) tells which robots asked for more than the wheels give.
        """
        v, omega = unicycle_from_velocity(self.target, self.heading,
                                          self.gains.projection_distance)
        omega = omega + self.turn_rate
        return self.update_wheels(wheels_from_unicycle(v, omega, self.robot.wheel_radius,
                                                       self.robot.track), dt)

    def update_wheels(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Saturate and ramp wheel-speed targets (n, 2); dead-reckon; return the command."""
        limit = self.robot.max_wheel_speed
        target = np.asarray(target, dtype=float)
        peak = _peak(target)
        self.saturated = peak > limit * (1 + 1e-12)
        target = _scale_down(target, peak, limit)
        self.wheels = limit_wheel_accel(target, self.wheels, self.robot.max_wheel_accel, dt)
        v, omega = unicycle_from_wheels(self.wheels, self.robot.wheel_radius, self.robot.track)
        self.odometry = integrate_unicycle(self.odometry, v, omega, dt)
        return self.wheels
