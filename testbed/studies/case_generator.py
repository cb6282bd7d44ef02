"""Generated cases for the held-out protocol (docs/trackers.md "The comparison protocol").

``generate(seed)`` draws one split of cases from a ``numpy.random.default_rng(seed)``: star
boundaries (lobes 3-8, amplitude 0-0.2, radius 0.9-1.8 m, redrawn until the whole formation,
d_max plus a robot's radius about the boundary, lies on the arena floor), sine boundaries
(amplitude, wavelength), repulsion a in [0.005, 0.1], rotation b, noise 0-0.01 m/sqrt(s) measurement
and environmental, chains of 3 to 15 robots, the linear saddle on both manifolds, a conservative
cellular flow given as gridded data (its separatrix between the two cells is the stable manifold
of the bottom saddle), the wind-driven gyres with drawn eps, I and start height on both manifolds,
and cases on the arena backend. Every case is a shipped scenario and ``--set`` overrides
(``Case``), so it runs through ``testbed compare`` and ``testbed sweep`` unchanged.

The splits are fixed by generator seed (``SPLITS``: ``tuning`` = 0, ``heldout`` = 1) and committed
as TOML files in ``testbed/suites/`` (``python -m testbed.studies.case_generator SPLIT`` prints
one); a case never sets a strategy parameter other than the team size, so no threshold or gain
can be fitted on the held-out split through its cases (the trackers' defaults live in their
modules). A gridded case names its grid in the file by its parameters (``grid``) rather than by a
path: the ``.npz`` is written on first use into the cache directory (``cache_dir``).
"""

from __future__ import annotations

import hashlib
import os
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomli_w

from robots.drive.msrv1 import MSRV1
from testbed.flows.boundary import StarFlow, StarParams
from testbed.flows.saddle import ARENA
from testbed.run.recorder import atomic_file
from testbed.run.start import straddle_problem
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario, toml_literal
from testbed.sim.backends import BACKENDS

__all__ = ["Case", "Suite", "SPLITS", "SUITE_DIR", "generate", "suite_text", "load_suite",
           "cache_dir", "cellular_grid", "star_fits", "start_problem", "STRATEGY_KEYS_ALLOWED"]

@dataclass(frozen=True)
class Case:
    """One scenario of a suite: a shipped name (or TOML path) and ``--set`` overrides."""

    label: str
    scenario: str
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    cases: tuple[Case, ...]


SPLITS = {"tuning": 0, "heldout": 1}
"""Generator seed of each split."""

SUITE_DIR = Path(__file__).resolve().parent.parent / "suites"
"""Where the committed split files live (``SPLIT.toml``)."""

STRATEGY_KEYS_ALLOWED = ("strategy.robots",)
"""The only strategy key a generated case sets: the team size, never a threshold or gain."""

D_MAX = 0.6
"""The arena scenarios' d_max (m): the formation reaches this far from the boundary."""

_NOISE_MAX = 0.01
_CELL_HEIGHT = 5.4
_CELL_NODES = 0.05
"""Grid spacing (m) of the cellular flow's samples."""


def _round(x: float, digits: int = 4) -> float:
    return float(round(float(x), digits))


def _set(key: str, value) -> str:
    return f"{key}={toml_literal(value)}"


def _noise(rng: np.random.Generator, overrides: list[str], environmental: bool = True,
           scale: float = 1.0) -> str:
    """Half the cases without noise, the others with measurement and (where the backend has it)
    environmental noise each drawn in (0, 0.01] m/sqrt(s) (times ``scale``, for paper units)."""
    if rng.random() < 0.5:
        return ""
    m = _round(rng.uniform(0.001, _NOISE_MAX) * scale, 5)
    overrides.append(_set("noise.measurement", m))
    tag = f"+m{m:.2g}"
    if environmental:
        e = _round(rng.uniform(0.001, _NOISE_MAX) * scale, 5)
        overrides.append(_set("noise.environmental", e))
        tag += f"e{e:.2g}"
    return tag


def star_fits(radius: float, amplitude: float, lobes: int, reach: float) -> bool:
    """Whether every point within ``reach`` of the star about the arena's centre, along the
    boundary's normal on either side, lies on the arena floor (the formation's extent)."""
    flow = StarFlow(StarParams(radius=radius, amplitude=amplitude, lobes=lobes))
    curve = flow.analytic_boundary()
    line = curve.polyline(2001)
    grad = curve.grad(line)
    normal = grad / np.linalg.norm(grad, axis=-1, keepdims=True)
    for side in (-1.0, 1.0):
        p = line + side * reach * normal
        if not (np.all(p[:, 0] >= ARENA.xmin) and np.all(p[:, 0] <= ARENA.xmax)
                and np.all(p[:, 1] >= ARENA.ymin) and np.all(p[:, 1] <= ARENA.ymax)):
            return False
    return True


_SHRINK = 0.9
"""Factor by which a chain's spacing shrinks until its start is a straddle (``start_problem``)."""


def start_problem(scenario: str, overrides: list[str]) -> str | None:
    """Why the start of the shipped ``scenario`` with ``overrides`` is not a straddle (every
    triple's straddlers on their sides of the boundary and of its tracker's normal, within
    d_max: ``testbed.run.start.straddle_problem``), or None. On a sharply lobed star the normal
    turns between a chain's trackers, and a shared straddler placed across from their arc
    midpoint can end beyond d_max or on the wrong side of a tracker's normal."""
    scn = load_scenario(scenario, [*overrides, "duration=0.1"])
    with build_world(scn) as world:
        return straddle_problem(world.truth, world.initial_poses[:, :2], world.triples,
                                scn.strategy.team.d_max)


def _reach() -> float:
    return D_MAX + MSRV1().circumscribed_radius


def _on_backend(rng: np.random.Generator, simulator, scenario: str, label: str,
                overrides: list[str]) -> Case:
    """The case of ``label`` and ``overrides`` with its noise drawn (``_noise``, environmental
    only where the backend has it), on the shipped ``scenario`` or, for a backend with bodies,
    its ``arena-`` version."""
    label += _noise(rng, overrides, environmental=simulator.environmental_noise)
    if simulator.bodies:
        return Case(f"arena-{label}", f"arena-{scenario}", tuple(overrides))
    return Case(label, scenario, tuple(overrides))


def _star(rng: np.random.Generator, k: int, backend: str) -> Case:
    while True:
        lobes = int(rng.integers(3, 9))
        amplitude = _round(rng.uniform(0.0, 0.2))
        radius = _round(rng.uniform(0.9, 1.8))
        if star_fits(radius, amplitude, lobes, _reach()):
            break
    a = _round(np.exp(rng.uniform(np.log(0.005), np.log(0.1))), 4)
    b = _round(rng.uniform(0.05, 0.15))
    phi = rng.uniform(0.0, 2 * np.pi)
    point = [_round(2.4 + radius * np.cos(phi)), _round(2.7 + radius * np.sin(phi))]
    overrides = [_set("flow.lobes", lobes), _set("flow.amplitude", amplitude),
                 _set("flow.radius", radius), _set("flow.a", a), _set("flow.b", b),
                 _set("start.points", [point]), _set("duration", 120.0)]
    label = f"star{k}-n{lobes}c{amplitude:.2g}R{radius:.3g}a{a:.2g}"
    simulator = BACKENDS.get(backend)
    robots = 3 if simulator.bodies or rng.random() < 0.6 else int(rng.choice([5, 7, 9, 15]))
    if robots > 3:
        # k trackers spread over at most 60 % of the boundary: the chain never closes on itself
        perimeter = float(np.sum(np.hypot(*np.diff(
            StarFlow(StarParams(radius=radius, amplitude=amplitude, lobes=lobes))
            .analytic_boundary().polyline(2001), axis=0).T)))
        spacing = _round(min(1.0, 0.6 * perimeter / ((robots - 1) // 2)), 3)
        overrides += [_set("strategy.robots", robots)]
        while start_problem("star", [*overrides, _set("start.spacing", spacing)]):
            spacing = _round(_SHRINK * spacing, 3)
        overrides.append(_set("start.spacing", spacing))
        label += f"-N{robots}"
    return _on_backend(rng, simulator, "star", label, overrides)


def _sine(rng: np.random.Generator, k: int, backend: str) -> Case:
    amplitude = _round(rng.uniform(0.1, 0.8))
    wavelength = _round(rng.uniform(1.5, 4.0))
    a = _round(np.exp(rng.uniform(np.log(0.005), np.log(0.1))), 4)
    b = _round(rng.uniform(0.06, 0.15))
    # the team moves in -x at speed b along the curve (P10); start at x = 4.3, stop by x = 0.7
    duration = _round(min(60.0, 3.6 / b), 1)
    overrides = [_set("flow.amplitude", amplitude), _set("flow.wavelength", wavelength),
                 _set("flow.a", a), _set("flow.b", b), _set("start.points", [[4.3, 2.7]]),
                 _set("duration", duration)]
    label = f"sine{k}-A{amplitude:.2g}w{wavelength:.3g}a{a:.2g}"
    return _on_backend(rng, BACKENDS.get(backend), "sine", label, overrides)


def _saddle(rng: np.random.Generator, k: int, manifold: str) -> Case:
    rate = _round(rng.uniform(0.1, 0.3))
    far = _round(rng.uniform(1.3, 2.2))
    side = 1.0 if rng.random() < 0.5 else -1.0
    point = [2.4, _round(2.7 + side * far)] if manifold == "stable" else \
        [_round(2.4 + side * far), 2.7]
    overrides = [_set("flow.rate", rate), _set("start.points", [point])]
    scenario = "saddle" if manifold == "stable" else "saddle-unstable"
    label = f"saddle{k}-{manifold}-r{rate:.2g}"
    label += _noise(rng, overrides)
    return Case(label, scenario, tuple(overrides))


def cellular_grid(speed: float, width: float) -> dict:
    """The arrays of the conservative cellular flow psi = speed (width / pi) sin(pi x / width)
    sin(pi y / H), H = 5.4 m, on [0, 2 width] x [0, H] (two counter-rotating cells; the line
    x = width between them is the stable manifold of the saddle (width, 0)), sampled every
    0.05 m in the layout ``testbed.flows.gridded`` reads."""
    x = np.linspace(0.0, 2 * width, int(round(2 * width / _CELL_NODES)) + 1)
    y = np.linspace(0.0, _CELL_HEIGHT, int(round(_CELL_HEIGHT / _CELL_NODES)) + 1)
    xx, yy = np.meshgrid(x, y)
    kx, ky = np.pi / width, np.pi / _CELL_HEIGHT
    u = -speed * (width / _CELL_HEIGHT) * np.sin(kx * xx) * np.cos(ky * yy)
    v = speed * np.cos(kx * xx) * np.sin(ky * yy)
    return {"t": np.zeros(1), "x": x, "y": y, "u": u[None], "v": v[None]}


def cache_dir() -> Path:
    """Where generated grids go: ``$LCS_TESTBED_CACHE``, else ``$XDG_CACHE_HOME/lcs-testbed``,
    else ``~/.cache/lcs-testbed``."""
    if os.environ.get("LCS_TESTBED_CACHE"):
        return Path(os.environ["LCS_TESTBED_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "lcs-testbed"


def _grid_path(grid: dict) -> Path:
    """The cached ``.npz`` of a cellular ``grid`` ({speed, width}), written (atomically) when
    missing; its name carries the digest of its parameters."""
    key = hashlib.sha256(tomli_w.dumps(grid).encode()).hexdigest()[:16]
    path = cache_dir() / "grids" / f"cellular-{key}.npz"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **cellular_grid(grid["speed"], grid["width"]))
    return path


def _cellular(rng: np.random.Generator, k: int, manifold: str) -> tuple[Case, dict]:
    """The cellular flow's separatrix: the stable manifold of the bottom saddle, descended from
    a start high on it, or (time-reversed) the unstable manifold of the top saddle, climbed from
    a start low on it."""
    speed = _round(rng.uniform(0.06, 0.15))
    width = _round(rng.uniform(1.8, 2.4))
    y = _round(rng.uniform(3.0, 4.6) if manifold == "stable" else rng.uniform(0.8, 2.4))
    overrides = [_set("flow.slug", "gridded"), _set("truth.kind", "pim"),
                 _set("truth.manifold", manifold),
                 _set("truth.region", [_round(width - 1.0), _round(width + 1.0), 0.0,
                                       _CELL_HEIGHT]),
                 _set("truth.half_width", 0.8), _set("truth.every", 60.0),
                 _set("truth.horizon", 200.0), _set("start.points", [[width, y]]),
                 _set("duration", 30.0)]
    label = f"cellular{k}-{manifold}-U{speed:.2g}W{width:.3g}y{y:.3g}"
    label += _noise(rng, overrides)
    return Case(label, "saddle", tuple(overrides)), {"speed": speed, "width": width}


def _gyre(rng: np.random.Generator, k: int) -> Case:
    """The wind-driven gyre's stable manifold (its unstable one is not drawn: the PIM truth
    finds no manifold on horizontal sections of the time-reversed gyre, docs/trackers.md)."""
    eps = _round(rng.uniform(0.0, 0.2))
    intensity = _round(rng.uniform(0.0, 0.02), 5)
    sigma = _round(np.sqrt(2 * intensity), 6)
    # below 38: every t = 0 manifold of eps <= 0.2 that the PIM truth traces reaches that high
    height = _round(rng.uniform(25.0, 38.0))
    overrides = [_set("flow.eps", eps), _set("noise.environmental", sigma),
                 _set("start.points", [[50.0, height]])]
    return Case(f"gyre{k}-eps{eps:.2g}I{intensity:.2g}y{height:.3g}", "double-gyre",
                tuple(overrides))


def generate(seed: int) -> tuple[tuple[Case, ...], dict[str, dict]]:
    """The cases of one split (15: 4 kinematic stars, 2 kinematic sines, an arena star and an
    arena sine, the saddle and the gridded cellular flow on each manifold, 3 gyres), and each
    gridded case's grid parameters by label. Deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    cases = [_star(rng, k, "kinematic") for k in range(4)]
    cases += [_sine(rng, k, "kinematic") for k in range(2)]
    cases += [_star(rng, 4, "pybullet"), _sine(rng, 2, "pybullet")]
    cases += [_saddle(rng, 0, "stable"), _saddle(rng, 1, "unstable")]
    grids = {}
    for k, manifold in enumerate(("stable", "unstable")):
        cellular, grid = _cellular(rng, k, manifold)
        cases.append(cellular)
        grids[cellular.label] = grid
    cases += [_gyre(rng, k) for k in range(3)]
    return tuple(cases), grids


def suite_text(split: str) -> str:
    """The TOML of split ``split`` (one of SPLITS), as committed in ``testbed/suites/``."""
    seed = SPLITS[split]
    cases, grids = generate(seed)
    rows = []
    for case in cases:
        row = {"label": case.label, "scenario": case.scenario, "overrides": list(case.overrides)}
        if case.label in grids:
            row["grid"] = grids[case.label]
        rows.append(row)
    head = (f"# The {split} split of the held-out protocol (docs/trackers.md \"The comparison "
            f"protocol\"):\n# generated by `python -m testbed.studies.case_generator {split} > "
            f"testbed/suites/{split}.toml`; do not edit.\n")
    return head + tomli_w.dumps({"split": split, "generator_seed": seed, "cases": rows})


def load_suite(split: str, path: Path | None = None) -> Suite:
    """The committed split ``split`` as a ``Suite``, each gridded case's grid written to the
    cache on first use and named by a ``flow.path`` override."""
    path = path or SUITE_DIR / f"{split}.toml"
    data = tomllib.loads(path.read_text())
    cases = []
    for row in data["cases"]:
        overrides = list(row["overrides"])
        if "grid" in row:
            overrides.insert(1, _set("flow.path", str(_grid_path(row["grid"]))))
        cases.append(Case(row["label"], row["scenario"], tuple(overrides)))
    return Suite(split, f"the {split} split: {len(cases)} generated cases, generator seed "
                 f"{data['generator_seed']} (testbed/suites/{split}.toml)", tuple(cases))


def main(argv: list[str]) -> int:
    if len(argv) != 1 or argv[0] not in SPLITS:
        print(f"usage: python -m testbed.studies.case_generator {{{','.join(SPLITS)}}}",
              file=sys.stderr)
        return 2
    sys.stdout.write(suite_text(argv[0]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
