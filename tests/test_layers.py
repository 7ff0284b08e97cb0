"""The package's layers (``docs/architecture.md``): the import graph of ``cadqn_sb3``, read
from the source with ``ast``, has no cycle between packages and no import against
:data:`ALLOWED`; within a package no two modules import each other (but for
:data:`MODULE_CYCLES_FOR_NOW`); the numpy-only packages import no learning library; and
importing the training envs loads no mission module.

Every import counts: at module level, inside functions (lazy), under ``TYPE_CHECKING``,
and the dotted module paths written as strings (PEP 562 export tables, Gymnasium entry
points). A package is ``cadqn_sb3.<name>``; a top-level module is a package of its own;
``cadqn_sb3`` (its ``__init__``, which registers the envs) is ``(root)``.
"""

import ast
import graphlib
import json
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

import cadqn_sb3

SOURCE = Path(cadqn_sb3.__file__).resolve().parent
ROOT = "(root)"

#: Package -> the packages it may import. Every package must be listed.
ALLOWED: dict[str, set[str]] = {
    "core": set(),
    "files": set(),
    "safe_files": set(),
    "portable": {"core", "safe_files"},
    "runtime": {"core", "portable", "files", "safe_files"},
    "baselines": {"core", "runtime"},
    "planners": {"runtime", "baselines", "portable"},
    "envs": {"core", "runtime"},
    ROOT: {"envs"},
    "policies": {"core", "envs"},
    "training": {ROOT, "core", "envs", "policies", "portable", "files", "safe_files"},
    "export": {ROOT, "core", "envs", "policies", "training", "portable", "files", "safe_files"},
    "studies": {"core", "runtime", "planners", "portable", "training", "files", "safe_files"},
    "cli": {
        ROOT,
        "core",
        "envs",
        "policies",
        "training",
        "export",
        "portable",
        "runtime",
        "planners",
        "studies",
        "files",
        "safe_files",
    },
    "__main__": {"cli"},
}
#: Module imports against :data:`ALLOWED` that are known and on their way out.
EXCEPTIONS_FOR_NOW: set[tuple[str, str]] = {
    # the deprecated alias ``python -m cadqn_sb3.training.pretrained`` runs the packaging
    # step, which moved to export/; the alias goes in the next release
    ("cadqn_sb3.training.pretrained", "cadqn_sb3.export.pretrained"),
}
#: Module imports inside one package that close a cycle, known and on their way out.
MODULE_CYCLES_FOR_NOW: set[tuple[str, str]] = {
    # MissionConfig calls check_limits, which names MissionConfig in its annotations
    ("cadqn_sb3.runtime.limits", "cadqn_sb3.runtime.config"),
}
#: The runtime's world: the mission, what it simulates and records, and the planner
#: interface. It imports none of :data:`DECISION`, so any planner can run in it.
WORLD = {
    f"cadqn_sb3.runtime.{name}"
    for name in (
        "config",
        "hale",
        "handover",
        "limits",
        "mission",
        "pictures",
        "planner",
        "result",
        "robots",
        "safety",
        "sensors",
        "sweep",
        "trace",
        "world",
    )
}
#: The runtime's CA-DQN decision modules: the planner and what only it uses.
DECISION = {
    f"cadqn_sb3.runtime.{name}"
    for name in ("allocation", "cadqn_planner", "context_grid", "memory", "policies", "robot_plan", "scenario", "search")
}
#: Packages that run on a robot computer (numpy and scipy) and the libraries they never import.
NUMPY_ONLY = {"core", "files", "safe_files", "portable", "runtime", "baselines", "planners"}
LEARNING = {"torch", "stable_baselines3", "sb3_contrib", "rl_zoo3", "gymnasium", "pettingzoo", "tensorboard"}

_MODULE_PATH = re.compile(r"^(cadqn_sb3(?:\.\w+)+)(?::\w+)?$")


def modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    out = {}
    for path in sorted(SOURCE.rglob("*.py")):
        parts = list(path.relative_to(SOURCE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def imported_names(name: str, path: Path) -> set[str]:
    """Every dotted name module ``name`` imports (``from a import b`` gives ``a.b``)."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            names.update(f"{base}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and (match := _MODULE_PATH.match(node.value)):
            names.add(match.group(1))
    return names


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (a name resolves to its longest module prefix)."""
    mods = modules()

    def resolve(dotted: str) -> str | None:
        while dotted and dotted not in mods:
            dotted = dotted.rpartition(".")[0]
        return dotted or None

    graph = {}
    for name, path in mods.items():
        targets = {resolve(n) for n in imported_names(name, path) if n.split(".")[0] == "cadqn_sb3"}
        graph[name] = {t for t in targets if t and t != name}
    return graph


def package(module: str) -> str:
    """The package a module belongs to."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ROOT


def cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (node -> the nodes it imports), or None."""
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError as error:
        return error.args[1]
    return None


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def test_every_package_has_its_place_in_the_map(graph):
    assert {package(m) for m in graph} == set(ALLOWED)


def test_no_import_goes_against_the_map(graph):
    wrong = sorted(
        (a, b)
        for a, targets in graph.items()
        for b in targets
        if package(a) != package(b) and package(b) not in ALLOWED[package(a)] and (a, b) not in EXCEPTIONS_FOR_NOW
    )
    assert not wrong, "imports against tests/test_layers.py ALLOWED: " + ", ".join(f"{a} -> {b}" for a, b in wrong)


def test_the_exceptions_are_still_needed(graph):
    assert {(a, b) for a, b in EXCEPTIONS_FOR_NOW | MODULE_CYCLES_FOR_NOW if b in graph.get(a, ())} == (
        EXCEPTIONS_FOR_NOW | MODULE_CYCLES_FOR_NOW
    )


def test_the_packages_import_each_other_without_a_cycle(graph):
    packages: dict[str, set[str]] = defaultdict(set)
    for a, targets in graph.items():
        packages[package(a)].update(package(b) for b in targets if (a, b) not in EXCEPTIONS_FOR_NOW)
        packages[package(a)].discard(package(a))
    found = cycle(dict(packages))
    assert found is None, "packages import each other: " + " -> ".join(found)


def test_the_map_itself_has_no_cycle():
    assert cycle(ALLOWED) is None


@pytest.mark.parametrize("name", sorted(ALLOWED))
def test_no_two_modules_of_a_package_import_each_other(graph, name):
    inside = {
        a: {b for b in targets if package(b) == name and (a, b) not in MODULE_CYCLES_FOR_NOW}
        for a, targets in graph.items()
        if package(a) == name
    }
    found = cycle(inside)
    assert found is None, "modules import each other: " + " -> ".join(found)


def test_every_runtime_module_is_the_world_or_a_decision_module(graph):
    runtime = {m for m in graph if m.startswith("cadqn_sb3.runtime.")}
    assert runtime == WORLD | DECISION and not WORLD & DECISION


def test_the_world_imports_no_decision_module(graph):
    wrong = sorted((a, b) for a in WORLD for b in graph[a] if b in DECISION)
    assert not wrong, "the world imports a decision module: " + ", ".join(f"{a} -> {b}" for a, b in wrong)


@pytest.mark.parametrize("name", sorted(NUMPY_ONLY))
def test_the_numpy_only_packages_import_no_learning_library(name):
    found = {
        (module, imported.split(".")[0])
        for module, path in modules().items()
        if package(module) == name
        for imported in imported_names(module, path)
        if imported.split(".")[0] in LEARNING
    }
    assert not found


def test_the_graph_sees_lazy_relative_and_string_imports(tmp_path):
    path = tmp_path / "__init__.py"
    path.write_text(
        "def f():\n    from cadqn_sb3.runtime import world\n"
        "from . import mission\n"
        "TABLE = {'x': 'cadqn_sb3.envs.conflict_env', 'y': 'cadqn_sb3.envs.conflict_env:ConflictEnv'}\n"
    )
    names = imported_names("cadqn_sb3.runtime", path)
    assert {"cadqn_sb3.runtime.world", "cadqn_sb3.runtime.mission", "cadqn_sb3.envs.conflict_env"} <= names


def test_a_cycle_is_found():
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) is not None
    assert cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.parametrize("env", ["conflict_env", "conflict_free_env"])
def test_importing_a_training_env_loads_no_mission_module(env):
    code = (
        f"import json, sys; import cadqn_sb3.envs.{env}; "
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith(('cadqn_sb3.', 'scipy')))))"
    )
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    mission = [m for m in loaded if m.startswith(("cadqn_sb3.runtime", "cadqn_sb3.baselines", "cadqn_sb3.planners", "scipy"))]
    mission += [m for m in loaded if m in ("cadqn_sb3.envs.swarm_mission", "cadqn_sb3.envs.mission_env")]
    assert not mission, f"importing cadqn_sb3.envs.{env} loads {len(mission)} mission modules: {', '.join(mission)}"
