"""``run.nc``: a run's time series as CF NetCDF trajectories, for tools that read CF files.

The same arrays as ``run.npz`` (docs/design.md "The run directory"), laid out as CF's
multidimensional trajectories with one common time axis (CF 1.8, H.4.1; the "1-D time" layout
that trajectory tools such as TrajAn read): dimensions ``trajectory`` (one robot each, its index
the row of ``run.npz``, ``cf_role = "trajectory_id"``), ``time``, ``team`` and ``tracker``. A
per-robot array (T, N) is stored (trajectory, time); a vector (T, N, 2) is split into its two
components (``true_xy`` into ``true_x``, ``true_y``), named as the columns of ``run.csv``.
Every variable has a ``long_name`` and, where it has one, its ``units`` (UDUNITS spelling):
metres and seconds, or ``1`` for a gyre in the paper's own nondimensional units
(``testbed.figures.style.flow_units``). Booleans are stored as xarray stores them (int8 with
``dtype = "bool"``), read back as booleans; ``mode`` and ``side`` carry CF ``flag_values`` and
``flag_meanings``. A backend's own series that ``NETCDF_FIELDS`` does not name is written whole,
its axes as in ``run.npz`` (dims ``time``, ``KEY_axis1``, ...), without units. Global
attributes: the CF ``featureType``, title, source, history, references, and the run's scenario,
seed, backend, strategy, control period, d_min, status and the testbed's version and git commit
(``testbed.run.rundir.netcdf_attributes``).

``NETCDF_FIELDS`` says where each ``run.npz`` key went, so a reader can map one onto the other.

The file is NetCDF3 (64-bit offset), written by scipy through xarray: every NetCDF library and
tool reads it, and it is written in about 10 ms where NetCDF4 through h5netcdf took 250 ms for
the same 1200-period run (about as long as the run itself), at the same size (float series
barely compress). NetCDF3 has no 64-bit integers: xarray stores an int64 series as int32 when its
values fit, and refuses it otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from robots.team import Mode
from testbed.figures.style import Units

__all__ = ["NETCDF_FIELDS", "NetcdfField", "cf_units", "write_netcdf"]


@dataclass(frozen=True)
class NetcdfField:
    """Where a ``run.npz`` key goes: its variable ``names`` (one, or one per component of its
    last axis), the dimension of its second axis (``per``: ``trajectory``, ``team``,
    ``tracker``), the ``units`` kind (``length``, ``speed``, ``rad``, ``rad s-1``, ``N m`` or
    "" for none) and a ``long_name`` per variable."""

    names: tuple[str, ...]
    per: str
    units: str
    long_names: tuple[str, ...]


def _pair(names: tuple[str, str], per: str, units: str, what: str,
          parts: tuple[str, str] = ("x", "y")) -> NetcdfField:
    return NetcdfField(names, per, units, tuple(f"{what}, {p}" for p in parts))


NETCDF_FIELDS: dict[str, NetcdfField] = {
    "true_xy": _pair(("true_x", "true_y"), "trajectory", "length", "true position of the robot"),
    "true_heading": NetcdfField(("true_heading",), "trajectory", "rad",
                                ("true heading of the robot, counter-clockwise from +x",)),
    "measured_xy": _pair(("measured_x", "measured_y"), "trajectory", "length",
                         "position of the robot as the localizer reported it"),
    "measured_uv": _pair(("measured_u", "measured_v"), "trajectory", "speed",
                         "flow velocity the robot measured", ("u", "v")),
    "command": NetcdfField(("V", "theta"), "trajectory", "",
                           ("commanded speed V", "commanded heading theta")),
    "mode": NetcdfField(("mode",), "trajectory", "", ("what the robot does this period",)),
    "saturated": NetcdfField(("saturated",), "trajectory", "",
                             ("the commanded speed was cut to the robot's top speed",)),
    "localizer_fresh": NetcdfField(("localizer_fresh",), "trajectory", "",
                                   ("the localizer gave a new pose this period",)),
    "estimate_xy": _pair(("estimate_x", "estimate_y"), "team", "length",
                         "the team's estimate of the boundary point"),
    "c_error": NetcdfField(("c_error",), "tracker", "length",
                           ("distance of the tracker C to the true boundary",)),
    "side": NetcdfField(("side",), "trajectory", "",
                        ("side of the true boundary the robot is on",)),
    "straddle_ok": NetcdfField(("straddle_ok",), "team", "",
                               ("every straddler pair of the team is on opposite sides",)),
    "estimate_error": NetcdfField(("estimate_error",), "team", "length",
                                  ("distance of the team's estimate to the true boundary",)),
    "wheel_speed": _pair(("wheel_speed_left", "wheel_speed_right"), "trajectory", "rad s-1",
                         "measured wheel speed", ("left", "right")),
    "wheel_command": _pair(("wheel_command_left", "wheel_command_right"), "trajectory",
                           "rad s-1", "wheel speed the drive commanded", ("left", "right")),
    "motor_torque": _pair(("motor_torque_left", "motor_torque_right"), "trajectory", "N m",
                          "applied motor torque", ("left", "right")),
    "drive_saturated": NetcdfField(("drive_saturated",), "trajectory", "",
                                   ("the drive cut a wheel command to its limits",)),
}
"""Each ``run.npz`` key and its variables in ``run.nc`` (module docstring)."""

_FLAGS = {
    "mode": (np.array([m.value for m in Mode], dtype=np.int8),
             " ".join(m.name.lower() for m in Mode)),
    "side": (np.array([-1, 0, 1], dtype=np.int8),
             "negative_side outside_truth_window positive_side"),
}
"""CF flags of the integer series: values and their meanings."""


def cf_units(units: Units) -> dict[str, str]:
    """UDUNITS strings of a run's ``units`` kinds: metres and seconds, or ``1`` for paper
    units (an empty ``Units`` field)."""
    length, time = units.length or "1", units.time or "1"
    speed = "1" if "1" in (length, time) else f"{length} {time}-1"
    return {"length": length, "time": time, "speed": speed, "rad": "rad",
            "rad s-1": "rad s-1" if time != "1" else "rad", "N m": "N m"}


def _variables(series: Mapping[str, np.ndarray], units: dict[str, str]) -> dict:
    data = {}
    for key, values in series.items():
        if key == "t":
            continue
        spec = NETCDF_FIELDS.get(key)
        if spec is None:  # a backend's own series: whole, its axes as run.npz has them
            dims = ("time", *(f"{key}_axis{k}" for k in range(1, values.ndim)))
            data[key] = (dims, values, {"long_name": key, "comment": "axes as in run.npz"})
            continue
        parts = [values[..., k] for k in range(len(spec.names))] if len(spec.names) > 1 \
            else [values]
        for name, part, long_name in zip(spec.names, parts, spec.long_names, strict=True):
            attrs = {"long_name": long_name}
            kind = {"V": "speed", "theta": "rad"}.get(name, spec.units)
            if kind:
                attrs["units"] = units[kind]
            if key in _FLAGS:
                attrs["flag_values"], attrs["flag_meanings"] = _FLAGS[key]
            data[name] = ((spec.per, "time"), np.ascontiguousarray(part.T), attrs)
    return data


def write_netcdf(path: Path, series: Mapping[str, np.ndarray], roles: Sequence[str],
                 teams: Sequence[slice], units: Units, attrs: Mapping[str, object]) -> None:
    """Write ``series`` (``run.npz``'s arrays) to ``path`` as CF trajectories (module
    docstring); ``roles`` and ``teams`` of the robots, ``units`` of the scenario, ``attrs`` the
    run's global attributes beside the CF ones (a None value is left out)."""
    import xarray as xr  # xarray only when a run directory is written

    kinds = cf_units(units)
    n = len(roles)
    team_of = np.empty(n, dtype=np.int32)
    for k, rows in enumerate(teams):
        team_of[rows] = k
    trackers = series["c_error"].shape[1] if "c_error" in series else 0
    coords = {
        "time": ("time", np.asarray(series["t"], dtype=float),
                 {"standard_name": "time", "long_name": "simulated time since the run's start",
                  "units": kinds["time"], "axis": "T"}),
        "trajectory": ("trajectory", np.arange(n, dtype=np.int32),
                       {"cf_role": "trajectory_id", "long_name": "robot (row of run.npz)"}),
        "role": ("trajectory", np.array(roles, dtype=object),
                 {"long_name": "the robot's role: straddler L or R, tracker C"}),
        "robot_team": ("trajectory", team_of, {"long_name": "the team the robot belongs to"}),
        "team": ("team", np.arange(len(teams), dtype=np.int32), {"long_name": "team"}),
        "tracker": ("tracker", np.arange(trackers, dtype=np.int32),
                    {"long_name": "tracker slot (a triple scored, in chain order)"}),
    }
    dataset = xr.Dataset(_variables(series, kinds), coords=coords, attrs={
        "Conventions": "CF-1.8",
        "featureType": "trajectory",
        "date_created": datetime.now(UTC).isoformat(timespec="seconds"),
        **{k: v for k, v in attrs.items() if v is not None},
    })
    dataset.to_netcdf(path, engine="scipy", format="NETCDF3_64BIT")
