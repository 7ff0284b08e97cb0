"""No module of the package calls a loader that can run code from a file.

The package's source is parsed (``ast``) and every call is checked: no ``yaml.load`` but
with the package's safe loader, no ``UnsafeLoader``/``FullLoader``/``unsafe_load``, no
``pickle``/``cloudpickle`` loads, no ``torch.load`` without ``weights_only=True``, no
``np.load(..., allow_pickle=True)``, and an SB3 ``.load`` only on the one opt-in path
(``--trust-checkpoint``). The scanner is itself tested on snippets of each form, so the
scan can fail.
"""

import ast
from pathlib import Path

import pytest
import yaml

import cadqn_sb3
from cadqn_sb3.safe_files import yaml_loader

PACKAGE = Path(cadqn_sb3.__file__).parent
#: (file relative to the package, function) where an SB3 algorithm's ``.load`` may be called.
TRUSTED_LOADS = {("training/checkpoint.py", "load_model")}
YAML_BANNED = {
    "unsafe_load",
    "unsafe_load_all",
    "full_load",
    "full_load_all",
    "load_all",
    "UnsafeLoader",
    "FullLoader",
    "Loader",
    "UnsafeConstructor",
}
PICKLE_MODULES = {"pickle", "cloudpickle", "dill", "joblib", "_pickle"}
PICKLE_BANNED = {"load", "loads", "Unpickler"}
SB3_ALGOS = {"DQN", "PPO", "A2C", "SAC", "TD3", "DDPG", "QRDQN", "MaskablePPO", "BaseAlgorithm"}


def _name(node: ast.AST) -> str:
    """``a.b.c`` for a Name/Attribute chain, ``''`` otherwise."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _name(node.value)
        return f"{head}.{node.attr}" if head else ""
    return ""


def _keyword(call: ast.Call, name: str) -> ast.AST | None:
    return next((k.value for k in call.keywords if k.arg == name), None)


def _is_true(node: ast.AST | None) -> bool:
    return isinstance(node, ast.Constant) and node.value is True


def _banned_imports(node: ast.ImportFrom, where: str) -> list[str]:
    """The unsafe loaders a ``from ... import`` brings in, as ``where:line: what``."""
    banned = YAML_BANNED | {"load"} if node.module == "yaml" else PICKLE_BANNED if node.module in PICKLE_MODULES else set()
    return [f"{where}:{node.lineno}: from {node.module} import {a.name}" for a in node.names if a.name in banned]


def _unsafe_call(node: ast.Call, where: str, function_of) -> str | None:
    """What makes the call ``node`` an unsafe load, as ``where:line: what``; None if it is not one."""
    line = node.lineno
    func = _name(node.func)
    head = func.rpartition(".")[0]
    attr = node.func.attr if isinstance(node.func, ast.Attribute) else func
    if func == "yaml.load":
        loader = _keyword(node, "Loader") or (node.args[1] if len(node.args) > 1 else None)
        if not (isinstance(loader, ast.Call) and _name(loader.func) == "yaml_loader"):
            return f"{where}:{line}: yaml.load without the package's safe loader"
        return None
    if head in PICKLE_MODULES and attr in PICKLE_BANNED:
        return f"{where}:{line}: {func}"
    if head in ("torch", "th") and attr == "load" and not _is_true(_keyword(node, "weights_only")):
        return f"{where}:{line}: {func} without weights_only=True"
    if (
        head in ("np", "numpy")
        and attr == "load"
        and not (isinstance(_keyword(node, "allow_pickle"), ast.Constant) and _keyword(node, "allow_pickle").value is False)
    ):
        return f"{where}:{line}: {func} without allow_pickle=False"
    if (
        attr == "load"
        and isinstance(node.func, ast.Attribute)
        and (head.split(".")[-1] in SB3_ALGOS or isinstance(node.func.value, ast.Subscript))
        and (where, function_of(node)) not in TRUSTED_LOADS
    ):
        return f"{where}:{line}: {func or 'ALGOS[...].load'} outside the --trust-checkpoint path"
    return None


def violations(source: str, where: str = "<snippet>") -> list[str]:
    """Every unsafe load in ``source``, as ``where:line: what``."""
    tree = ast.parse(source)
    found = []
    parents = {}
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            parents[child] = node

    def function_of(node: ast.AST) -> str:
        while node in parents:
            node = parents[node]
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                return node.name
        return ""

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            found += _banned_imports(node, where)
        if isinstance(node, ast.Attribute) and _name(node.value) == "yaml" and node.attr in YAML_BANNED:
            found.append(f"{where}:{getattr(node, 'lineno', 0)}: yaml.{node.attr}")
        if isinstance(node, ast.Call) and (problem := _unsafe_call(node, where, function_of)) is not None:
            found.append(problem)
    return found


def test_no_module_of_the_package_calls_an_unsafe_loader():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += violations(path.read_text(), str(path.relative_to(PACKAGE)))
    assert found == []


def test_the_one_trusted_load_is_still_there():
    """The allow-list names a real call (else the scan would pass vacuously for it)."""
    source = (PACKAGE / "training" / "checkpoint.py").read_text()
    assert violations(source, "elsewhere.py") == [
        "elsewhere.py:"
        + next(
            f"{n.lineno}: DQN.load outside the --trust-checkpoint path"
            for n in ast.walk(ast.parse(source))
            if isinstance(n, ast.Call) and _name(n.func) == "DQN.load"
        )
    ]


def test_the_package_yaml_loader_is_a_safe_loader():
    assert issubclass(yaml_loader(), yaml.SafeLoader)


@pytest.mark.parametrize(
    "snippet",
    [
        "yaml.load(f, Loader=yaml.UnsafeLoader)",
        "yaml.load(f)",
        "yaml.unsafe_load(f)",
        "yaml.full_load(f)",
        "from yaml import UnsafeLoader",
        "pickle.loads(b)",
        "pickle.load(f)",
        "cloudpickle.loads(b)",
        "pickle.Unpickler(f).load()",
        "from pickle import loads",
        "torch.load(f)",
        "th.load(f, weights_only=False)",
        "np.load(f, allow_pickle=True)",
        "np.load(f)",
        "DQN.load(path)",
        "MaskablePPO.load(path)",
        "ALGOS[algo].load(path)",
    ],
)
def test_the_scanner_catches_each_unsafe_form(snippet):
    assert violations(snippet), snippet


@pytest.mark.parametrize(
    "snippet",
    [
        "yaml.load(text, Loader=yaml_loader())",
        "yaml.safe_load(text)",
        "th.load(f, map_location='cpu', weights_only=True)",
        "np.load(f, allow_pickle=False)",
        "pickletools.genops(data)",
    ],
)
def test_the_scanner_passes_the_safe_forms(snippet):
    assert violations(snippet) == []
