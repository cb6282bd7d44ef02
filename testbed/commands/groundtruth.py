"""``testbed flows``, ``testbed ftle`` and ``testbed pim``: the ground truth from the shell.

Outputs are written atomically (``testbed.run.recorder.atomic_directory``):
``ftle`` writes ``DIR/ftle.npz`` (``x`` (nx), ``y`` (ny), ``ftle`` (ny, nx),
and the scalars ``t0``, ``T``, ``backward``) and ``DIR/ftle.png``; with
``--t0 START:STOP:STEP`` one field per t0 (``ftle_series``): ``t0`` (nt) and
``ftle`` (nt, ny, nx), the picture of the first; ``pim``
writes ``DIR/manifold.npz`` (``points`` (n, 2), and ``closed``: a loop, whose last point is
its first) and ``DIR/manifold.png``; it is a ``[truth] kind = "curve"`` file.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from testbed.commands import FORCE_HELP, add_format_option, out_path
from testbed.errors import UsageError
from testbed.figures.groundtruth import plot_ftle, plot_manifold
from testbed.figures.style import flow_units
from testbed.flows import FLOWS, Box, Flow, flow_parameters, make_flow
from testbed.groundtruth import Grid, flow_rate, ftle_series, manifold, ridges
from testbed.groundtruth.pim import progress as pim_progress
from testbed.run.recorder import atomic_directory
from testbed.settings.scenario import parse_value

__all__ = ["DEFAULT_T", "MAX_GRID_NODES", "register"]

DEFAULT_T = {
    "double-gyre": 15.0,
    "wind-double-gyre": 8.0,
    "saddle": 5.0,
    "sine": 40.0,
    "star": 40.0,
}
"""FTLE integration time per flow, in its own time unit. The standard gyre: 15, as
in Shadden et al.; the wind-driven one: 8, the same number of e-foldings of
its saddle (rate pi^2 A / s = 2 against 1); the saddle: 5 s, so that every
arena point stays within one arena of it (its FTLE is exactly its rate); the
boundary flows: 40 s, one to two e-foldings of the default repulsion
(2 a |grad gamma|^2 with a = 0.01), over which the curve shows as a ridge
while the particles stay near the arena. Other flows: 10 / their largest rate."""

_GRID = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")
T0_HELP = "start time, or START:STOP:STEP for one field per t0 (STOP excluded, like --seeds A:B)"
MAX_SERIES_VALUES = 50_000_000
"""The most FTLE values of one ``--t0 START:STOP:STEP`` series (fields x nodes): 400 MB."""
MAX_GRID_NODES = 4_000_000
"""The largest ``--grid`` NX x NY (2000 x 2000): the FTLE field and its flow map hold a few
float64 arrays of this many nodes (about 200 MB)."""


def _params(pairs: list[str] | None) -> dict[str, Any]:
    """``--param KEY=VALUE`` pairs, each value read as TOML (like ``--set``)."""
    out: dict[str, Any] = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        key = key.strip()
        if not sep or not key or not value.strip():
            raise UsageError(f"--param expects KEY=VALUE, got {pair!r}")
        if key in out:
            raise UsageError(f"--param {key} given twice")
        out[key] = parse_value(value.strip())
    return out


def _flow(args) -> Flow:
    return make_flow(args.flow, **_params(args.param))


def _floats(text: str, count: int, option: str, form: str) -> list[float]:
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        raise UsageError(f"{option} expects {count} finite numbers {form}, got {text!r}")
    return values


def _grid(text: str | None, box: Box) -> Grid:
    if text is None:
        return Grid.covering(box)
    match = _GRID.match(text)
    if not match or min(int(match[1]), int(match[2])) < 3:
        raise UsageError(f"--grid expects NXxNY with NX, NY >= 3 (e.g. 201x101), got {text!r}")
    nx, ny = int(match[1]), int(match[2])
    if nx * ny > MAX_GRID_NODES:
        raise UsageError(f"--grid {text}: {nx * ny} nodes, more than the largest grid accepted "
                         f"({MAX_GRID_NODES} nodes, e.g. 2000x2000)")
    return Grid(box, nx, ny)


def _region(text: str | None, flow: Flow) -> Box:
    if text is None:
        return flow.domain
    xmin, xmax, ymin, ymax = _floats(text, 4, "--region", "XMIN,XMAX,YMIN,YMAX")
    if not (xmin < xmax and ymin < ymax):
        raise UsageError(f"--region needs XMIN < XMAX and YMIN < YMAX, got {text!r}")
    return Box(xmin, xmax, ymin, ymax)


def _default_out(kind: str, args) -> Path:
    return Path("runs") / f"{kind}-{args.flow}{'-backward' if args.backward else ''}"


def _flows_cmd(args) -> int:
    for spec in FLOWS.specs():
        doc = spec.build.__doc__
        summary = doc.strip().splitlines()[0] if doc else ""
        print(f"{spec.name}: {summary}")
        for name, default in flow_parameters(spec.name).items():
            print(f"    {name} = {'(required)' if default is None else repr(default)}")
    return 0


def _finite_t0(args) -> None:
    if not np.isfinite(args.t0):
        raise UsageError(f"--t0 must be finite, got {args.t0!r}")


def parse_t0s(text: str) -> tuple[float, list[float] | None]:
    """``--t0``: (t0, None) for one time, (START, [START, START + STEP, ...]) for
    START:STOP:STEP (STOP excluded); UsageError in one line otherwise."""
    form = "a time or START:STOP:STEP with START < STOP and STEP > 0 (e.g. 0:10:0.5)"
    try:
        values = [float(p) for p in text.split(":")]
    except ValueError:
        values = []
    if len(values) not in (1, 3) or not all(np.isfinite(values)):
        raise UsageError(f"--t0 expects {form}, got {text!r}")
    if len(values) == 1:
        return values[0], None
    start, stop, step = values
    if not (start < stop and step > 0):
        raise UsageError(f"--t0 expects {form}, got {text!r}")
    count = math.ceil((stop - start) / step - 1e-9)
    return start, [start + k * step for k in range(count)]


def _ftle_cmd(args) -> int:
    t0, series = parse_t0s(args.t0)
    flow = _flow(args)
    if args.T is not None and not args.T > 0:
        raise UsageError(f"--T must be > 0, got {args.T!r}")
    T = args.T if args.T is not None else DEFAULT_T.get(args.flow) or \
        10.0 / max(flow_rate(flow, t0, 1.0), 1e-12)
    grid = _grid(args.grid, flow.domain)
    t0s = [t0] if series is None else series
    if len(t0s) * grid.nx * grid.ny > MAX_SERIES_VALUES:
        raise UsageError(f"--t0 {args.t0}: {len(t0s)} fields of {grid.nx}x{grid.ny} nodes, more "
                         f"than the {MAX_SERIES_VALUES} FTLE values accepted; take a larger STEP "
                         "or a smaller --grid")
    out = Path(args.out) if args.out else _default_out("ftle", args)
    with atomic_directory(out, force=args.force) as tmp:
        fields = ftle_series(flow, grid, t0s, T, backward=args.backward,
                             progress=series is not None)
        lines = ridges(fields[0], grid.x, grid.y)
        if series is None:
            np.savez_compressed(tmp / "ftle.npz", x=grid.x, y=grid.y, ftle=fields[0], t0=t0, T=T,
                                backward=args.backward)
        else:
            np.savez_compressed(tmp / "ftle.npz", x=grid.x, y=grid.y, ftle=fields,
                                t0=np.array(t0s), T=T, backward=args.backward)
        direction = "backward" if args.backward else "forward"
        which = "" if series is None else f" (first of {len(t0s)})"
        plot_ftle(tmp / "ftle.png", grid.x, grid.y, fields[0], lines,
                  f"{args.flow}: {direction} FTLE, t0 = {t0:g}{which}",
                  flow_units(args.flow, mapped=False), T, backward=args.backward)
    fields_note = "" if series is None else f", {len(t0s)} fields"
    print(f"wrote {out / 'ftle.npz'} and {out / 'ftle.png'} ({grid.nx}x{grid.ny} grid, "
          f"T = {T:g}{fields_note}, {len(lines)} ridges in the first)")
    return 0


def _pim_cmd(args) -> int:
    _finite_t0(args)
    flow = _flow(args)
    x0, y0, x1, y1 = _floats(args.segment, 4, "--segment", "X0,Y0,X1,Y1")
    segment = np.array([[x0, y0], [x1, y1]])
    region = _region(args.region, flow)
    out = Path(args.out) if args.out else _default_out("pim", args)
    with atomic_directory(out, force=args.force) as tmp:
        with pim_progress(f"pim {args.flow}"):
            lines = manifold(flow, segment, region, args.t0, backward=args.backward)
        points = np.vstack(lines)
        closed = len(lines) == 1 and np.array_equal(points[0], points[-1])
        np.savez_compressed(tmp / "manifold.npz", points=points, closed=closed)
        curve = flow.analytic_boundary(stable=not args.backward)
        which = "unstable" if args.backward else "stable"
        plot_manifold(tmp / "manifold.png", flow, args.t0, region, segment, lines,
                      None if curve is None else curve.polyline(400),
                      f"{args.flow}: {which} manifold by PIM triples, t = {args.t0:g}",
                      flow_units(args.flow, mapped=False))
    print(f"wrote {out / 'manifold.npz'} and {out / 'manifold.png'} ({len(points)} points)")
    return 0


def _common(p, series: bool = False) -> None:
    p.add_argument("flow", metavar="FLOW", help=f"one of: {', '.join(FLOWS.names())}")
    p.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="a flow parameter (repeatable); see 'testbed flows'")
    if series:
        p.add_argument("--t0", default="0", help=T0_HELP)
    else:
        p.add_argument("--t0", type=float, default=0.0, help="start time")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    add_format_option(p)


def register(sub) -> None:
    p = sub.add_parser("flows", help="list the flows and their parameters with defaults")
    p.set_defaults(func=_flows_cmd)

    p = sub.add_parser("ftle", help="FTLE field and its ridges (ftle.npz, ftle.png)")
    _common(p, series=True)
    p.add_argument("--T", type=float, help="integration time |T| (default per flow)")
    p.add_argument("--grid", metavar="NXxNY",
                   help=f"grid nodes (default 201 along the long side; at most {MAX_GRID_NODES} "
                   "in all)")
    p.add_argument("--backward", action="store_true",
                   help="integrate from t0 to t0 - T (attracting LCS)")
    p.add_argument("--out", type=out_path, metavar="DIR",
                   help="output directory (default runs/ftle-FLOW)")
    p.set_defaults(func=_ftle_cmd)

    p = sub.add_parser("pim", help="a manifold by PIM triples (manifold.npz, manifold.png)")
    _common(p)
    p.add_argument("--segment", required=True, metavar="X0,Y0,X1,Y1",
                   help="a saddle-straddle segment J across the manifold")
    p.add_argument("--region", metavar="XMIN,XMAX,YMIN,YMAX",
                   help="the region D of the escape times (default the flow's domain)")
    p.add_argument("--backward", action="store_true", help="the unstable manifold instead")
    p.add_argument("--out", type=out_path, metavar="DIR",
                   help="output directory (default runs/pim-FLOW)")
    p.set_defaults(func=_pim_cmd)
