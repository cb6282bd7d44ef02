"""The layout rules of docs/design.md, read from the source with ``ast``.

- ``robots/`` is the onboard software: it imports numpy, scipy, the standard library and
  itself, nothing else (never testbed, pybullet, cv2, matplotlib, pydantic, tqdm, dask), and
  importing any of its modules loads none of those.
- ``testbed/`` is layered, low to high, as in ``LAYERS``; no import, at module level or inside
  a function, names a higher layer than the importing module's own.
- No import cycle between testbed's subpackages at module level (imports inside functions
  and under ``if TYPE_CHECKING:`` run later or never, so they cannot close a cycle).
- No private (underscored) module or name is imported from outside its own subpackage.

Each failure names file:line.
"""

from __future__ import annotations

import ast
import functools
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ROBOTS_ALLOWED = frozenset({"__future__", "numpy", "scipy", "robots", *sys.stdlib_module_names})
ROBOTS_FORBIDDEN = ("testbed", "pybullet", "cv2", "matplotlib", "pydantic", "tqdm", "dask")

LAYERS = (
    ("", "errors", "logs", "validation", "os_signals", "registry"),
    ("flows", "groundtruth", "sensors", "sim", "arena", "cameras"),
    ("settings",),
    ("scoring",),
    ("figures",),
    ("run",),
    ("envs", "transport"),
    ("studies",),
    ("report",),
    ("commands", "cli", "__main__"),
)
"""testbed's parts (subpackages and top-level modules; "" is ``testbed/__init__.py``) by
layer, low to high: the errors and the diagnostics (logs), the one validation mechanism, the OS
signals and the registries of the pluggable kinds; the components of the
world, each with its own settings types; the scenario, which assembles those settings into one
validated whole; scoring; figures; running a scenario; the learning environments around one
run; studies made of many runs; the report pages of their directories; the command line."""
LAYER = {part: rank for rank, parts in enumerate(LAYERS) for part in parts}


@dataclass(frozen=True)
class Import:
    where: str
    """file:line of the import statement."""
    module: str
    """The absolute module imported (for ``from a import b``, ``a.b`` if b is a module, else a)."""
    module_level: bool
    """Runs when the importing module is imported (not in a function, not TYPE_CHECKING)."""
    name: str | None = None
    """The name taken from the module by ``from a import b``."""


def _package(path: Path) -> list[str]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.is_dir() or path.with_suffix(".py").is_file()


@functools.cache
def imports(path: Path) -> tuple[Import, ...]:
    """Every import statement of ``path``, relative ones made absolute (read once)."""
    package = _package(path)
    if path.name != "__init__.py":
        package = package[:-1]
    found: list[Import] = []

    def visit(node: ast.AST, module_level: bool) -> None:
        for child in ast.iter_child_nodes(node):
            where = f"{path.relative_to(ROOT)}:{getattr(child, 'lineno', 0)}"
            if isinstance(child, ast.Import):
                found.extend(Import(where, alias.name, module_level) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    base = ".".join(package[:len(package) - child.level + 1] +
                                    ([base] if base else []))
                for alias in child.names:
                    module = f"{base}.{alias.name}"
                    found.append(Import(where, module if _is_module(module) else base,
                                        module_level, alias.name))
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                visit(child, False)
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.body:
                    visit(ast.Module(body=[stmt], type_ignores=[]), False)
                for stmt in child.orelse:
                    visit(ast.Module(body=[stmt], type_ignores=[]), module_level)
            else:
                visit(child, module_level)

    visit(ast.parse(path.read_text(), str(path)), True)
    return tuple(found)


def _sources(package: str) -> list[Path]:
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"no Python files under {package}/"
    return files


def _part(module: str) -> str | None:
    """The testbed part a module belongs to ("" for the package itself), or None."""
    names = module.split(".")
    if names[0] != "testbed":
        return None
    return names[1] if len(names) > 1 and names[1] in LAYER else ""


# --- robots/: the onboard software ---------------------------------------------------------


def test_robots_import_only_numpy_scipy_the_standard_library_and_robots():
    bad = [f"{imp.where}: imports {imp.module}" for path in _sources("robots")
           for imp in imports(path) if imp.module.split(".")[0] not in ROBOTS_ALLOWED]
    assert not bad, "robots/ must stay numpy/scipy only:\n" + "\n".join(bad)


_LOAD_EACH = """
import importlib, json, sys
forbidden, loaded = sys.argv[1].split(","), {}
for name in sys.argv[2:]:
    importlib.import_module(name)
    found = [f for f in forbidden if f in sys.modules]
    if found:  # from here on every module would seem to load it: name the first one
        loaded[name] = found
        break
print(json.dumps(loaded))
"""


def test_importing_any_robots_module_loads_no_testbed_or_simulator_package():
    modules = [".".join(_package(path)) for path in _sources("robots")]
    done = subprocess.run([sys.executable, "-c", _LOAD_EACH, ",".join(ROBOTS_FORBIDDEN),
                           *modules], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = json.loads(done.stdout)
    assert not loaded, f"importing robots modules loads forbidden packages: {loaded}"


# --- testbed/: the world, in layers --------------------------------------------------------


def test_every_testbed_module_has_a_layer():
    parts = {_package(path)[1] if len(_package(path)) > 1 else "" for path in _sources("testbed")}
    assert not parts - set(LAYER), f"parts of testbed/ in no layer of LAYERS: {parts - set(LAYER)}"


def test_no_testbed_import_runs_up_a_layer():
    bad = []
    for path in _sources("testbed"):
        here = _part(".".join(_package(path)))
        for imp in imports(path):
            there = _part(imp.module)
            if there is not None and LAYER.get(there, -1) > LAYER[here]:
                bad.append(f"{imp.where}: {here or 'testbed'} (layer {LAYER[here]}) imports "
                           f"{imp.module} ({there}, layer {LAYER[there]})")
    assert not bad, "imports up a layer:\n" + "\n".join(sorted(set(bad)))


def _cycle(graph: dict[str, dict[str, str]]) -> list[str] | None:
    """One cycle of ``graph`` (node -> successor -> an example file:line) as its nodes, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for succ in sorted(graph.get(node, {})):
            if state.get(succ) == 1:
                return stack[stack.index(succ):] + [succ]
            if succ not in state and (found := walk(succ)):
                return found
        state[node] = 2
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := walk(node)):
            return found
    return None


def _cycles(graph: dict[str, dict[str, str]]) -> list[str]:
    """Every cycle of ``graph`` found by naming one and cutting its last edge, each with the
    file:line of its imports (``graph`` loses those edges)."""
    cycles = []
    while cycle := _cycle(graph):
        cycles.append(" -> ".join(cycle) + " (" + ", ".join(
            f"{a} -> {b} at {graph[a][b]}" for a, b in zip(cycle, cycle[1:], strict=False)) + ")")
        del graph[cycle[-2]][cycle[-1]]
    return cycles


def test_no_import_cycle_between_testbed_subpackages():
    graph: dict[str, dict[str, str]] = {}
    for path in _sources("testbed"):
        here = _part(".".join(_package(path)))
        for imp in imports(path):
            there = _part(imp.module)
            if imp.module_level and there is not None and there != here:
                graph.setdefault(here, {}).setdefault(there, imp.where)
    cycles = _cycles(graph)
    assert not cycles, "import cycles between subpackages:\n" + "\n".join(cycles)


def test_no_import_cycle_between_testbed_modules():
    """Every import counts here, in a function or under TYPE_CHECKING too: a circle of modules
    is one whether or not an import is put off to let it load (a package is its ``__init__``)."""
    graph: dict[str, dict[str, str]] = {}
    for path in _sources("testbed"):
        here = ".".join(_package(path))
        for imp in imports(path):
            if imp.module.split(".")[0] == "testbed" and imp.module != here:
                graph.setdefault(here, {}).setdefault(imp.module, imp.where)
    cycles = _cycles(graph)
    assert not cycles, "import cycles between modules:\n" + "\n".join(cycles)


def _private(imp: Import) -> bool:
    names = [*imp.module.split("."), imp.name or ""]
    return any(n.startswith("_") and not n.startswith("__") for n in names)


def test_no_module_takes_a_private_name_from_another_part():
    """A leading underscore keeps a module or name to its own subpackage (robots' to robots)."""
    bad = []
    for path in _sources("testbed"):
        here = _part(".".join(_package(path)))
        for imp in imports(path):
            there = _part(imp.module)
            if _private(imp) and (there != here or imp.module.startswith("robots")):
                bad.append(f"{imp.where}: {here or 'testbed'} takes {imp.module}"
                           + (f".{imp.name}" if imp.name else ""))
    assert not bad, "private names used outside their part:\n" + "\n".join(bad)


def test_the_import_reader_sees_every_kind_of_import(tmp_path, monkeypatch):
    """The reader behind the layer checks, on a module written here."""
    package = tmp_path / "testbed" / "scoring"
    package.mkdir(parents=True)
    (tmp_path / "testbed" / "figures").mkdir()
    for module in ("cli.py", "figures/plots.py", "scoring/metrics.py"):
        (tmp_path / "testbed" / module).touch()
    (package / "x.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "import testbed.run.world\n"
        "from . import metrics\n"
        "from ..figures import plots\n"
        "from testbed import cli\n"
        "from testbed.run.world import _simulator\n"
        "if TYPE_CHECKING:\n"
        "    from testbed.studies import sweep\n"
        "def f():\n"
        "    from testbed.commands import run\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    found = {(imp.module, imp.module_level) for imp in imports(package / "x.py")}
    assert found >= {("testbed.run.world", True), ("testbed.scoring.metrics", True),
                     ("testbed.figures.plots", True), ("testbed.cli", True),
                     ("testbed.studies", False), ("testbed.commands", False)}
    assert ("testbed.studies", True) not in found and ("testbed.commands", True) not in found
    assert [imp.name for imp in imports(package / "x.py") if _private(imp)] == ["_simulator"]
    assert _cycle({"a": {"b": "1"}, "b": {"c": "2"}, "c": {"a": "3"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b": "1"}, "b": {}}) is None
    assert _cycles({"a": {"b": "1"}, "b": {"a": "2", "b": "3"}}) == [
        "a -> b -> a (a -> b at 1, b -> a at 2)", "b -> b (b -> b at 3)"]


# --- the pluggable kinds: chosen by a registry's spec, never by comparing names --------------

KIND_KEYS = frozenset({"backend", "mode", "kind", "slug"})
"""The scenario keys that choose a component of a pluggable kind (docs/design.md "Registries"):
``backend``, ``localizer.mode``, ``truth.kind`` and ``start.kind``, ``flow.slug``."""
KIND_REGISTRIES = frozenset({
    "testbed/registry.py", "testbed/flows/__init__.py", "testbed/sim/backends.py",
    "testbed/cameras/localizer_modes.py", "testbed/settings/starts.py",
    "testbed/groundtruth/truths.py"})
"""The modules that hold a kind's registry and specs: the only ones that may name a kind."""


@functools.cache
def _kind_names() -> frozenset[str]:
    from testbed.cameras.localizer_modes import LOCALIZERS
    from testbed.flows import FLOWS
    from testbed.groundtruth.truths import TRUTHS
    from testbed.settings.starts import STARTS
    from testbed.sim.backends import BACKENDS

    return frozenset(name for kinds in (BACKENDS, LOCALIZERS, TRUTHS, STARTS, FLOWS)
                     for name in kinds.names())


def _chooses_a_kind(node: ast.expr) -> bool:
    """``node`` reads a key that chooses a kind: ``scn.backend``, ``loc.mode``, ``kind`` ..."""
    name = node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", None)
    return name in KIND_KEYS


def kind_comparisons(path: Path) -> list[str]:
    """file:line of every ``==`` or ``!=`` between a key that chooses a kind and a kind's name
    in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if not isinstance(node, ast.Compare):
            continue
        sides = [node.left, *node.comparators]
        for op, left, right in zip(node.ops, sides, sides[1:], strict=False):
            if not isinstance(op, ast.Eq | ast.NotEq):
                continue
            for key, value in ((left, right), (right, left)):
                if (_chooses_a_kind(key) and isinstance(value, ast.Constant)
                        and value.value in _kind_names()):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: "
                                 f"{ast.unparse(node)}")
    return found


def test_no_module_dispatches_on_a_kind_by_comparing_its_name():
    """What a backend, localizer mode, truth kind, start kind or flow can do is a look-up of its
    spec in the kind's registry (``BACKENDS.get(scn.backend).bodies``), so that a plug-in of
    any kind works like a built-in."""
    bad = [hit for path in _sources("testbed") if str(path.relative_to(ROOT))
           not in KIND_REGISTRIES for hit in kind_comparisons(path)]
    assert not bad, "dispatch on a kind's name outside its registry:\n" + "\n".join(bad)


def test_the_kind_check_sees_a_comparison_of_a_kind_name(tmp_path, monkeypatch):
    (tmp_path / "x.py").write_text('if scn.backend == "pybullet" or "truth" != mode:\n'
                                   '    pass\nif label == "pybullet":\n    pass\n')
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert [hit.split(": ")[0] for hit in kind_comparisons(tmp_path / "x.py")] == ["x.py:1",
                                                                                   "x.py:1"]
