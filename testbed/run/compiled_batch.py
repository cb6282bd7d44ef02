"""The compiled batch period: runs of the batch engine's most common case advanced as numba
kernels over a batch axis (docs/performance.md "Where the batch and arena goals stand").

The case: kinematic runs with a compiled flow kernel, one team, the paper tracker on a chain
that loses no robot (``robots.team.engine.StraddleChain``, ``robots.trackers.paper``), a
perfect radio, the truth localizer without latency or dropout; every noise (the localizer's,
the probe's, the environment's) is drawn ahead, for all periods, from copies of each run's own
streams. For those each control period of every run of a group is three calls, whatever the
number of runs:

1. ``decide`` (compiled): the period recorded as sensed, the samples taken into each team's
   buffer (``SampleHistory.update``), each tracker's J_t laid, interpolated by IDW and scored
   (``PaperTracker.command_batch``), the straddlers' targets, switching and return guard, the
   low-pass estimate (``StraddleChain._finish``);
2. the saturation in numpy (``robots.team.goto.saturate``) and the through-water velocity, as
   in the kinematic step: numpy's ``arctan2`` (and, where numpy dispatches AVX-512, its ``cos``
   and ``sin``) differ from libm's, and numpy's elementwise functions give each run's robots the
   same bits in a batch as alone;
3. ``advance`` (compiled): the commands recorded, the RK4 integration
   (``testbed.sim.kinematic``), the domain check, and the next period sensed (``FlowProbe``),
   each run at its own period (the vector env's sub-envs reset at different times).

Every operation is the one the Python path does, in its order: CPython's ``hypot`` and numpy's
pairwise sums compiled (``testbed.flows.exact_math``), numpy's ``hypot`` and BLAS products as
numba calls them. So each record is bit for bit the run's own (``tests/testbed/run/
test_compiled_batch.py``). ``robots/`` keeps the plain Python definition; this is the
testbed's compiled copy of it, and the test is what ties the two.

A run that leaves the case mid-way (a robot leaves the domain or meets no flow, a degenerate
formation) is given back undone (``COMPILED_LEFT``); the caller runs it again on the stepper,
from its world, which this module reads and never changes.
"""

from __future__ import annotations

import copy
import functools
import math
import time
from collections.abc import Sequence

import numpy as np

from robots.estimators.history import PERIOD_SLACK
from robots.estimators.idw import COINCIDENT
from robots.team.contract import Mode
from robots.team.engine import StraddleChain
from robots.team.goto import saturate
from robots.team.segment import segment_fractions, through_fractions
from robots.team.straddler import EDGE_TOL
from robots.trackers.paper import PaperTracker
from testbed.flows.compiled import cached_jit
from testbed.flows.exact_math import cpython_hypot, pairwise_sum
from testbed.flows.steppers import rk4_held_step
from testbed.run.runner import RunRecord, control_periods
from testbed.run.world import World
from testbed.sensors.localizer import TruthLocalizer
from testbed.sensors.probe import kernel_sampler
from testbed.sim.kinematic import KinematicSimulator, batch_key

__all__ = ["COMPILED", "COMPILED_LEFT", "DONE", "LEFT_DOMAIN", "RUNNING", "compiled_key",
           "draw_noise", "kernels", "not_compiled_because", "run_compiled",
           "world_not_compiled_because"]

COMPILED = "compiled"
"""``RunRecord.engine`` of a run done by this module."""

COMPILED_LEFT = "stepper: left the compiled case at t = {t:.6g} ({why})"
"""``RunRecord.engine`` of a run given back undone and run again on the stepper."""

_TINY = np.finfo(float).tiny
_COINCIDENT2 = COINCIDENT * COINCIDENT
_RULES = {"cosine": 0, "dot": 1}
_PATHS = {"through_tracker": 0, "straddlers": 1}
_SWITCHINGS = {"hysteresis": 0, "memoryless": 1}
RUNNING, DONE, LEFT_DOMAIN, _DEGENERATE = 0, 1, 2, 3
_WHY = {LEFT_DOMAIN: "a robot outside the domain or without flow",
        _DEGENERATE: "a degenerate formation"}
_SETTINGS = ("d_min", "d_max", "gain", "top_speed", "arrive_tol", "filter_tau", "return_margin",
             "min_gap", "lookahead")
_TRACKER, _ACTIVE, _PASSIVE = int(Mode.TRACKER), int(Mode.ACTIVE), int(Mode.PASSIVE)


def not_compiled_because(world: World) -> str | None:
    """Why ``world``'s run is outside the compiled case (module docstring), None when inside."""
    if (why := world_not_compiled_because(world)) is not None:
        return why
    if len(world.strategies) != 1:
        return "more than one team"
    team = world.strategies[0]
    if type(team) is not StraddleChain:
        return f"the team is a {type(team).__name__} (robot losses or another strategy)"
    others = {type(t).__name__ for t in team.tracker_for.values() if type(t) is not PaperTracker}
    if others:
        return f"trackers other than the paper tracker ({', '.join(sorted(others))})"
    return None


def world_not_compiled_because(world: World) -> str | None:
    """Why the world side of ``world`` (simulator, radios, localizer, probe) is outside what
    ``advance`` and the drawn noise stand for, None when inside: what a run needs besides its
    team (``not_compiled_because``), and all that the vector environment needs, whose agent
    is the team (``testbed.envs.vector``)."""
    sim = world.simulator
    if not isinstance(sim, KinematicSimulator) or batch_key(sim) is None:
        return "not a kinematic run with a compiled flow kernel"
    if any(radio is not None for radio in world.radios):
        return "a radio between the robots"
    loc = world.localizer
    if type(loc) is not TruthLocalizer or (loc.settings.latency, loc.settings.dropout) != (0, 0):
        return "a localizer other than the truth without latency or dropout"
    if world.probe._compiled is None or world.probe._compiled.kernel is not sim._compiled.kernel:
        return "a probe without the simulator's flow kernel"
    return None


def compiled_key(world: World) -> tuple:
    """What the runs of one compiled group share (``world`` inside the case): the simulator's
    batch key and the shapes and choices the kernels are built for."""
    team = world.strategies[0]
    paper = next(iter(team.tracker_for.values())).settings
    s = team.settings
    return (batch_key(world.simulator), s.robots, s.history, s.switching,
            paper.segment_points, paper.segment_path, paper.qb_rule)


@functools.cache
def kernels(kernel):
    """The compiled ``decide`` and ``advance`` of one flow kernel (module docstring), cached on
    disk (``cached_jit``)."""

    def decide(k, status, t, xy, seen, flow, hp, hf, hs, active, fval, fstamp, settings,
               triples, served, given, estimator, left, right, path, rule, switching,
               vel, r_t, r_xy, r_heading, r_mxy, r_muv, r_mode, r_fresh, r_est, heading,
               seen_on):
        n_runs, depth, n = hp.shape[0], hp.shape[1], hp.shape[2]
        n_trackers = triples.shape[0]
        m_left, m_right = left.size, right.size
        m = m_left + 1 + m_right if path == 0 else left.size
        s_count = 3 * depth
        segment = np.empty((m, 2))
        d2 = np.empty((m, s_count))
        sp = np.empty((s_count, 2))
        sf = np.empty((s_count, 2))
        centre = np.empty((n_trackers, 2))
        normal = np.empty((n_trackers, 2))
        move = np.empty((n_trackers, 2))
        target = np.empty((n, 2))
        seg_flow = np.empty((m, 2))
        score = np.empty(m)
        uc = np.empty(2)
        mxy = np.empty((n, 2))
        for b in range(n_runs):
            if status[b] != RUNNING:
                continue
            d_min, d_max, gain, top = settings[b, 0], settings[b, 1], settings[b, 2], \
                settings[b, 3]
            arrive_tol, tau, margin = settings[b, 4], settings[b, 5], settings[b, 6]
            min_gap, lookahead = settings[b, 7], settings[b, 8]
            tb = t[b]
            mxy[:] = xy[b]  # TruthLocalizer.observe: the true pose, plus its noise
            if seen_on[b]:
                for i in range(n):
                    mxy[i, 0] += seen[b, k, i, 0]
                    mxy[i, 1] += seen[b, k, i, 1]
            # the period as sensed (Stepper.step): truth localizer without noise
            r_t[b, k] = tb
            for i in range(n):
                r_xy[b, k, i, 0], r_xy[b, k, i, 1] = xy[b, i, 0], xy[b, i, 1]
                r_heading[b, k, i] = heading[b, i]
                r_mxy[b, k, i, 0], r_mxy[b, k, i, 1] = mxy[i, 0], mxy[i, 1]
                r_muv[b, k, i, 0], r_muv[b, k, i, 1] = flow[b, i, 0], flow[b, i, 1]
                r_fresh[b, k, i] = True
            # SampleHistory.update
            for i in range(n):
                total = mxy[i, 0] + mxy[i, 1]
                total += flow[b, i, 0] + flow[b, i, 1]
                total += tb
                fresh = np.isfinite(total) and tb > hs[b, 0, i]
                if not fresh:
                    continue
                if depth > 1 and hs[b, 0, i] >= hs[b, 1, i] + min_gap:
                    for slot in range(depth - 1, 0, -1):
                        hp[b, slot, i, 0], hp[b, slot, i, 1] = hp[b, slot - 1, i, 0], \
                            hp[b, slot - 1, i, 1]
                        hf[b, slot, i, 0], hf[b, slot, i, 1] = hf[b, slot - 1, i, 0], \
                            hf[b, slot - 1, i, 1]
                        hs[b, slot, i] = hs[b, slot - 1, i]
                hp[b, 0, i, 0], hp[b, 0, i, 1] = mxy[i, 0], mxy[i, 1]
                hf[b, 0, i, 0], hf[b, 0, i, 1] = flow[b, i, 0], flow[b, i, 1]
                hs[b, 0, i] = tb
            x, u = hp[b, 0], hf[b, 0]
            # each tracker: PaperTracker.command_batch and _steer
            for j in range(n_trackers):
                lo, c, hi = triples[j, 0], triples[j, 1], triples[j, 2]
                xl0, xl1, xc0, xc1 = x[lo, 0], x[lo, 1], x[c, 0], x[c, 1]
                xr0, xr1, uc0, uc1 = x[hi, 0], x[hi, 1], u[c, 0], u[c, 1]
                if path == 0:  # discretize_through
                    for q in range(m_left):
                        segment[q, 0] = xl0 + left[q] * (xc0 - xl0)
                        segment[q, 1] = xl1 + left[q] * (xc1 - xl1)
                    segment[m_left, 0], segment[m_left, 1] = xc0, xc1
                    for q in range(m_right):
                        segment[m_left + 1 + q, 0] = xc0 + right[q] * (xr0 - xc0)
                        segment[m_left + 1 + q, 1] = xc1 + right[q] * (xr1 - xc1)
                else:  # discretize
                    for q in range(m):
                        segment[q, 0] = xl0 + left[q] * (xr0 - xl0)
                        segment[q, 1] = xl1 + left[q] * (xr1 - xl1)
                # the triple's samples, slot by slot, robots in index order (TripleSamples)
                first = min(lo, hi)
                for slot in range(depth):
                    for r in range(3):
                        sp[3 * slot + r, 0] = hp[b, slot, first + r, 0]
                        sp[3 * slot + r, 1] = hp[b, slot, first + r, 1]
                        sf[3 * slot + r, 0] = hf[b, slot, first + r, 0]
                        sf[3 * slot + r, 1] = hf[b, slot, first + r, 1]
                # idw_interpolate
                for q in range(m):
                    for s in range(s_count):
                        dx = segment[q, 0] - sp[s, 0]
                        dy = segment[q, 1] - sp[s, 1]
                        dx *= dx
                        dy *= dy
                        d2[q, s] = dx + dy
                for q in range(m):
                    near = False
                    for s in range(s_count):
                        if d2[q, s] <= _COINCIDENT2:
                            near = True
                    if near:  # idw_interpolate's coincident rows: the samples met
                        for s in range(s_count):
                            d2[q, s] = 1.0 if d2[q, s] <= _COINCIDENT2 else 0.0
                    else:
                        for s in range(s_count):
                            d2[q, s] = 1.0 / d2[q, s]
                np.dot(d2, sf, seg_flow)  # numpy's BLAS product, as numba calls it
                for q in range(m):
                    total = pairwise_sum(d2[q])
                    seg_flow[q, 0] /= total
                    seg_flow[q, 1] /= total
                # select_q_b (P6)
                uc[0], uc[1] = uc0, uc1
                np.dot(seg_flow, uc, score)
                if rule == 0:  # _cosine
                    for q in range(m):
                        score[q] /= max(np.hypot(seg_flow[q, 0], seg_flow[q, 1]), _TINY)
                best = 0
                for q in range(1, m):
                    if np.isnan(score[best]):
                        break
                    if score[q] > score[best] or np.isnan(score[q]):
                        best = q
                if uc0 != 0.0 or uc1 != 0.0:
                    qb0, qb1 = segment[best, 0], segment[best, 1]
                    ub0, ub1 = seg_flow[best, 0], seg_flow[best, 1]
                else:
                    qb0, qb1, ub0, ub1 = xc0, xc1, 0.0, 0.0
                # lookahead_target (P3) and the go-to command (P1)
                speed = cpython_hypot(ub0, ub1)
                if speed == 0.0:
                    p0, p1 = qb0, qb1
                else:
                    scale = lookahead / speed
                    p0, p1 = qb0 + scale * ub0, qb1 + scale * ub1
                centre[j, 0], centre[j, 1] = p0, p1
                move[j, 0], move[j, 1] = gain * (p0 - xc0) - uc0, gain * (p1 - xc1) - uc1
                # projected_normal (P4)
                ax, ay = xr0 - xl0, xr1 - xl1
                speed = cpython_hypot(uc0, uc1)
                if speed == 0.0:
                    length = cpython_hypot(ax, ay)
                    if length == 0.0:
                        status[b] = _DEGENERATE
                        break
                    nx, ny = ax / length, ay / length
                else:
                    nx, ny = -uc1 / speed, uc0 / speed
                    if nx * ax + ny * ay < 0.0:
                        nx, ny = -nx, -ny
                normal[j, 0], normal[j, 1] = nx, ny
            if status[b] != RUNNING:
                continue
            # StraddleChain._finish: targets, go-to, switching
            for i in range(n):
                target[i, 0], target[i, 1] = x[i, 0], x[i, 1]
            for j in range(n_trackers):
                target[triples[j, 1], 0], target[triples[j, 1], 1] = centre[j, 0], centre[j, 1]
            low, high = -d_min, d_min
            n_straddlers = given.shape[0]
            for s in range(n_straddlers):
                i = given[s, 0, 0]
                ja, ea = given[s, 0, 1], given[s, 0, 2]
                wa = low if ea == 0 else high
                ax, ay = centre[ja, 0] + wa * normal[ja, 0], centre[ja, 1] + wa * normal[ja, 1]
                if given[s, 1, 1] < 0:
                    target[i, 0], target[i, 1] = ax, ay
                else:
                    jb, eb = given[s, 1, 1], given[s, 1, 2]
                    wb = low if eb == 0 else high
                    bx = centre[jb, 0] + wb * normal[jb, 0]
                    by = centre[jb, 1] + wb * normal[jb, 1]
                    target[i, 0], target[i, 1] = 0.5 * (ax + bx), 0.5 * (ay + by)
            for i in range(n):
                vel[b, i, 0] = gain * (target[i, 0] - x[i, 0]) - u[i, 0]
                vel[b, i, 1] = gain * (target[i, 1] - x[i, 1]) - u[i, 1]
                r_mode[b, k, i] = _TRACKER
            for j in range(n_trackers):
                vel[b, triples[j, 1], 0], vel[b, triples[j, 1], 1] = move[j, 0], move[j, 1]
            for s in range(n_straddlers):
                i = given[s, 0, 0]
                a0, a1 = served[s, 0], served[s, 1]
                if a1 < 0:
                    xc, yc = x[a0, 0], x[a0, 1]
                else:
                    xc, yc = 0.5 * (x[a0, 0] + x[a1, 0]), 0.5 * (x[a0, 1] + x[a1, 1])
                xi, yi, pi, qi = x[i, 0], x[i, 1], target[i, 0], target[i, 1]
                to_tracker, to_target = cpython_hypot(xi - xc, yi - yc), \
                    cpython_hypot(pi - xi, qi - yi)
                outside = not (d_min * (1 + EDGE_TOL) < to_tracker < d_max * (1 - EDGE_TOL))
                if switching == 0 and active[b, s]:
                    on = to_target > arrive_tol
                else:
                    on = outside
                if not on:
                    on = margin > 0.0 and cpython_hypot(vel[b, i, 0], vel[b, i, 1]) > \
                        margin * top
                active[b, s] = on
                if not on:
                    vel[b, i, 0], vel[b, i, 1] = 0.0, 0.0
                r_mode[b, k, i] = _ACTIVE if on else _PASSIVE
            # LowPass.update on the middle tracker's newest sample (P7)
            stamp = hs[b, 0, estimator]
            if stamp > fstamp[b]:
                if not np.isfinite(fstamp[b]):
                    fval[b, 0], fval[b, 1] = x[estimator, 0], x[estimator, 1]
                else:
                    g = 1.0 if tau == 0.0 else -math.expm1(-(stamp - fstamp[b]) / tau)
                    vx, vy = fval[b, 0], fval[b, 1]
                    fval[b, 0] = vx + g * (x[estimator, 0] - vx)
                    fval[b, 1] = vy + g * (x[estimator, 1] - vy)
                fstamp[b] = stamp
            r_est[b, k, 0, 0], r_est[b, k, 0, 1] = fval[b, 0], fval[b, 1]

    def advance(ks, status, periods, t, t0, period, xy, heading, flow, params, box, speed,
                course, vel, saturated, h, n_sub, r_command, r_saturated, felt, felt_on,
                measured, measured_on):
        n_runs, n = xy.shape[0], xy.shape[1]
        for b in range(n_runs):
            if status[b] != RUNNING:
                continue
            k = ks[b]  # the run's own period
            for i in range(n):
                r_command[b, k, i, 0], r_command[b, k, i, 1] = speed[b, i], course[b, i]
                r_saturated[b, k, i] = saturated[b, i]
            p = params[b]
            for sub in range(n_sub):  # the kinematic integrator, noise-free (dw = 0)
                tk = t[b] + sub * h
                for i in range(n):
                    x1, y1 = rk4_held_step(kernel, p, tk, xy[b, i, 0], xy[b, i, 1], h,
                                           vel[b, i, 0], vel[b, i, 1])
                    if felt_on[b]:  # Euler-Maruyama: the period's drawn increments
                        xy[b, i, 0] = x1 + felt[b, k, sub, i, 0]
                        xy[b, i, 1] = y1 + felt[b, k, sub, i, 1]
                    else:  # the zeros a noise-free run adds
                        xy[b, i, 0] = x1 + 0.0
                        xy[b, i, 1] = y1 + 0.0
            for i in range(n):
                heading[b, i] = course[b, i]
                if not (box[b, 0] <= xy[b, i, 0] <= box[b, 1]
                        and box[b, 2] <= xy[b, i, 1] <= box[b, 3]):
                    status[b] = LEFT_DOMAIN
            if status[b] != RUNNING:
                continue
            if k + 1 == periods[b]:
                status[b] = DONE
                continue
            t[b] = t0[b] + (k + 1) * period[b]  # KinematicSimulator.t, in whole periods
            for i in range(n):  # FlowProbe.measure
                flow[b, i, 0], flow[b, i, 1] = kernel(t[b], xy[b, i, 0], xy[b, i, 1], p)
                if measured_on[b]:  # the probe's noise
                    flow[b, i, 0] += measured[b, k + 1, i, 0]
                    flow[b, i, 1] += measured[b, k + 1, i, 1]

    return cached_jit(decide), cached_jit(advance)


def _layout(team: StraddleChain) -> dict[str, np.ndarray]:
    """The chain's shape as the kernels read it: triples (K, 3); per straddler the robot and
    its J_hat ends given (S, 2, 3: robot, triple, end; -1 where one) and its trackers
    (S, 2, -1 where one)."""
    f = team.chain
    given = np.full((len(f.straddlers), 2, 3), -1, dtype=np.int64)
    served = np.full((len(f.straddlers), 2), -1, dtype=np.int64)
    for s, (i, mine) in enumerate(zip(f.straddlers, f.served, strict=True)):
        ends = [(j, 0 if triple[0] == i else 1) for j, triple in enumerate(f.triples)
                if i in (triple[0], triple[2])]
        for slot, (j, end) in enumerate(ends):
            given[s, slot] = (i, j, end)
        given[s, :, 0] = i
        served[s, :len(mine)] = mine
    return {"triples": np.array(f.triples, dtype=np.int64), "given": given, "served": served,
            "estimator": f.estimator}


def _settings_row(world: World) -> list[float]:
    """The run's scalars the kernels read, in the order of ``_SETTINGS``."""
    team = world.strategies[0]
    s = team.settings
    return [s.d_min, s.d_max, s.gain, s.top_speed, s.arrive_tol, s.filter_tau, s.return_margin,
            s.history_period * (1.0 - PERIOD_SLACK),  # SampleHistory's least gap
            next(iter(team.tracker_for.values())).settings.lookahead]


def draw_noise(worlds: Sequence[World], periods: np.ndarray, n_sub: int
               ) -> dict[str, np.ndarray]:
    """Every run's noise for all its periods, drawn ahead from copies of its streams (the
    worlds' own stay as they were): a stream's draws in one call are its draws one period at a
    time. "seen": the localizer's position noise (B, T, N, 2), "measured": the probe's
    (B, T, N, 2), "felt": the environment's increments (B, T, n_sub, N, 2), each with a flag per
    run ("..._on"), and "turned": the localizer's heading noise (B, T, N), which the team does
    not read; a kind no run has is (B, 1, ...) and unread."""
    n_runs, n, most = len(worlds), len(worlds[0].initial_poses), int(periods.max())
    drawn: dict[str, list] = {"seen": [], "turned": [], "measured": [], "felt": []}
    for w, count in zip(worlds, periods.tolist(), strict=True):
        loc, probe, sim = w.localizer.settings, w.probe, w.simulator
        rng = copy.deepcopy(w.localizer.rng)
        per = 2 * n * (loc.position_sigma > 0) + n * (loc.heading_sigma > 0)
        raw = rng.standard_normal((count, per)) if per else None  # position, then heading
        drawn["seen"].append(None if not loc.position_sigma > 0 else
                             loc.position_sigma * raw[:, :2 * n].reshape(count, n, 2))
        drawn["turned"].append(None if not loc.heading_sigma > 0 else
                               loc.heading_sigma * raw[:, per - n:])
        drawn["measured"].append(None if not probe.sigma > 0 else
                                 probe.sigma / np.sqrt(probe.period)
                                 * copy.deepcopy(probe.rng).standard_normal((count, n, 2)))
        drawn["felt"].append(None if not sim.environmental_sigma > 0 else
                             sim._noise_scale
                             * copy.deepcopy(sim.rng).standard_normal((count, n_sub, n, 2)))
    out = {}
    for kind, shape in (("seen", (n, 2)), ("turned", (n,)), ("measured", (n, 2)),
                        ("felt", (n_sub, n, 2))):
        on = np.array([d is not None for d in drawn[kind]])
        full = np.zeros((n_runs, most if on.any() else 1, *shape))
        for b in np.flatnonzero(on):
            full[b, :len(drawn[kind][b])] = drawn[kind][b]
        out[kind], out[kind + "_on"] = full, on
    return out


def run_compiled(worlds: Sequence[World]) -> tuple[list[RunRecord | None], list[str | None]]:
    """Run ``worlds`` (one ``compiled_key``, each inside the case) to their ends together: their
    records in order, and None for a run that left the case with the reason beside it
    (``COMPILED_LEFT``). The worlds are read, never changed."""
    started = time.perf_counter()
    first = worlds[0]
    team0 = first.strategies[0]
    paper = next(iter(team0.tracker_for.values())).settings
    s0 = team0.settings
    layout = _layout(team0)
    n_runs, n, depth = len(worlds), s0.robots, s0.history
    sims = [w.simulator for w in worlds]
    periods = np.array([control_periods(w.scenario) for w in worlds], dtype=np.int64)
    n_periods = int(periods.max())
    if paper.segment_path == "through_tracker":
        left, right = (f[:, 0].copy() for f in through_fractions(paper.segment_points))
    else:
        left, right = segment_fractions(paper.segment_points)[:, 0].copy(), np.zeros(0)
    settings = np.array([_settings_row(w) for w in worlds])
    poses = np.array([w.initial_poses for w in worlds], dtype=float)
    xy, heading = poses[:, :, :2].copy(), poses[:, :, 2].copy()
    params = np.array([sim._compiled.params for sim in sims], dtype=float)
    box = np.array([[w.flow.domain.xmin, w.flow.domain.xmax, w.flow.domain.ymin,
                     w.flow.domain.ymax] for w in worlds])
    t0 = np.zeros(n_runs)
    period = np.array([sim.control_period for sim in sims], dtype=float)
    t = t0.copy()
    kernel = sims[0]._compiled.kernel
    decide, advance = kernels(kernel)
    sampler = kernel_sampler(kernel)
    noise = draw_noise(worlds, periods, n_sub=sims[0]._n_sub)
    flow = np.array([sampler(params[b], float(t[b]), np.ascontiguousarray(xy[b]))
                     for b in range(n_runs)])
    for b in np.flatnonzero(noise["measured_on"]):  # FlowProbe.measure, the first period
        flow[b] = flow[b] + noise["measured"][b, 0]
    status = np.where(periods == 0, DONE, RUNNING).astype(np.int64)
    hp = np.full((n_runs, depth, n, 2), np.inf)
    hf = np.zeros((n_runs, depth, n, 2))
    hs = np.full((n_runs, depth, n), -np.inf)
    active = np.zeros((n_runs, len(layout["given"])), dtype=np.bool_)
    fval, fstamp = np.zeros((n_runs, 2)), np.full(n_runs, -np.inf)
    vel = np.zeros((n_runs, n, 2))
    series = {"t": np.zeros((n_runs, n_periods)),
              "true_xy": np.zeros((n_runs, n_periods, n, 2)),
              "true_heading": np.zeros((n_runs, n_periods, n)),
              "measured_xy": np.zeros((n_runs, n_periods, n, 2)),
              "measured_uv": np.zeros((n_runs, n_periods, n, 2)),
              "command": np.zeros((n_runs, n_periods, n, 2)),
              "mode": np.zeros((n_runs, n_periods, n), dtype=np.int8),
              "saturated": np.zeros((n_runs, n_periods, n), dtype=bool),
              "localizer_fresh": np.zeros((n_runs, n_periods, n), dtype=bool),
              "estimate_xy": np.zeros((n_runs, n_periods, 1, 2))}
    top = settings[:, 3:4]
    h, n_sub = sims[0].settings.rk4_step, sims[0]._n_sub
    for k in range(n_periods):
        if not (status == RUNNING).any():
            break
        decide(k, status, t, xy, noise["seen"], flow, hp, hf, hs, active, fval, fstamp, settings,
               layout["triples"], layout["served"], layout["given"], layout["estimator"],
               left, right, _PATHS[paper.segment_path], _RULES[paper.qb_rule],
               _SWITCHINGS[s0.switching], vel, series["t"], series["true_xy"],
               series["true_heading"], series["measured_xy"], series["measured_uv"],
               series["mode"], series["localizer_fresh"], series["estimate_xy"], heading,
               noise["seen_on"])
        speed, course, saturated = saturate(vel, top)  # numpy's hypot and arctan2, as run
        through = np.empty_like(vel)  # KinematicSimulator._drift_and_noise
        np.multiply(speed, np.cos(course), out=through[..., 0])
        np.multiply(speed, np.sin(course), out=through[..., 1])
        advance(np.full(n_runs, k), status, periods, t, t0, period, xy, heading, flow, params,
                box, speed, course, through, saturated, h, n_sub, series["command"],
                series["saturated"], noise["felt"], noise["felt_on"], noise["measured"],
                noise["measured_on"])
    share = (time.perf_counter() - started) / n_runs
    records: list[RunRecord | None] = []
    reasons: list[str | None] = []
    for b in range(n_runs):
        if status[b] != DONE:
            records.append(None)
            reasons.append(COMPILED_LEFT.format(t=float(t[b]), why=_WHY[int(status[b])]))
            continue
        kept = {key: np.ascontiguousarray(value[b, :periods[b]])
                for key, value in series.items()}
        records.append(RunRecord(kept, [], "completed", share, engine=COMPILED))
        reasons.append(None)
    return records, reasons
