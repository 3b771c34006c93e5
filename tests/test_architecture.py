"""The house rules as a test: no import cycle (imports inside functions counted), layers that run
one way, library code never importing CLI commands, imports inside functions only for optional
dependencies, every ``__all__`` name defined, and no module over the size limit."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("adapter", "bench", "metrics", "mjcf_scenes")
MAX_LINES = 500
# Modules still over MAX_LINES, each to be split by concept, with the ceiling they may not pass
# meanwhile; remove an entry when its module is split (the test says so).
OVERSIZE: dict[str, int] = {
}
# Optional dependencies: the only imports allowed inside functions (each with an install hint).
OPTIONAL = ("ray", "imageio", "matplotlib", "mujoco.egl", "mujoco.osmesa", "optuna", "mink", "pybvh")
# Layers, lowest first: a module may import its own layer and the layers below, never above.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("mjcf_scenes.geometry",),
    ("metrics",),
    ("mjcf_scenes",),
    ("adapter",),
    ("bench.errors", "bench.io", "bench.locks", "bench.flags", "bench.toml_table"),
    ("bench.clips", "bench.probe"),
    ("bench.motion_gen", "bench.spaces", "bench.evaluation"),
    ("bench.pipeline", "bench.methods"),
    ("bench.studies",),
    ("bench.reports", "bench.perf"),
    ("bench.commands",),
    ("bench.cli", "bench.__main__", "bench"),
)


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for f in (REPO / pkg).rglob("*.py"):
            parts = f.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            mods[name] = f
    return mods


MODULES = _modules()


def _owner(target: str) -> str | None:
    """The project module an import name resolves to (a package face counts as its package)."""
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(imported name, inside a function) for every runtime import; TYPE_CHECKING blocks skipped."""
    tree = ast.parse(path.read_text())
    out: list[tuple[str, bool]] = []

    def visit(node: ast.AST, in_func: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            if isinstance(child, ast.Import):
                out.extend((a.name, in_func) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.module and not child.level:
                out.append((child.module, in_func))
                out.extend((f"{child.module}.{a.name}", in_func) for a in child.names)
            visit(child, in_func or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef))

    visit(tree, False)
    return out


GRAPH: dict[str, set[str]] = {}
LOCAL: dict[str, set[str]] = {}
for _name, _path in MODULES.items():
    for _target, _in_func in _imports(_path):
        _dep = _owner(_target) if _target.split(".")[0] in PACKAGES else None
        if _dep and _dep != _name and not _name.startswith(_dep + "."):
            GRAPH.setdefault(_name, set()).add(_dep)
        if _in_func and not any(_target == o or _target.startswith(o + ".") for o in OPTIONAL):
            LOCAL.setdefault(_name, set()).add(_target)


def _layer(mod: str) -> int:
    best, depth = -1, -1
    for i, names in enumerate(LAYERS):
        for n in names:
            if (mod == n or mod.startswith(n + ".")) and len(n) > depth:
                best, depth = i, len(n)
    assert best >= 0, f"{mod} is in no layer of tests/test_architecture.py"
    return best


def test_no_import_cycles() -> None:
    """Tarjan's strongly connected components over the whole import graph."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in MODULES:
        if v not in index:
            strong(v)
    assert not cycles, cycles


def test_layers_run_one_way() -> None:
    bad = [f"{m} (layer {_layer(m)}) imports {d} (layer {_layer(d)})"
           for m, deps in GRAPH.items() for d in deps if _layer(d) > _layer(m)]
    assert not bad, "\n".join(bad)


def test_only_the_cli_imports_command_modules() -> None:
    bad = [f"{m} imports {d}" for m, deps in GRAPH.items() for d in deps
           if d.startswith("bench.commands.") and _layer(m) < _layer("bench.commands")]
    assert not bad, bad


def test_imports_inside_functions_only_for_optional_dependencies() -> None:
    assert not LOCAL, {k: sorted(v) for k, v in LOCAL.items()}


def test_adapter_imports_neither_mujoco_nor_bench() -> None:
    for name, path in MODULES.items():
        if name.split(".")[0] == "adapter":
            names = [t for t, _ in _imports(path)]
            assert not [t for t in names if t.split(".")[0] in ("mujoco", "bench")], name


@pytest.mark.parametrize("name", sorted(n for n, p in MODULES.items() if p.name == "__init__.py"))
def test_every_all_name_exists(name: str) -> None:
    mod = importlib.import_module(name)
    missing = [n for n in getattr(mod, "__all__", ()) if not hasattr(mod, n)]
    assert not missing, f"{name}.__all__ names {missing} that do not exist"


def test_no_module_over_the_size_limit() -> None:
    sizes = {n: len(p.read_text().splitlines()) for n, p in MODULES.items()}
    over = {n: s for n, s in sizes.items() if s > MAX_LINES and s > OVERSIZE.get(n, 0)}
    assert not over, f"modules over {MAX_LINES} lines: {over} (split them by concept)"
    stale = [n for n in OVERSIZE if sizes.get(n, 0) <= MAX_LINES]
    assert not stale, f"remove {stale} from OVERSIZE: they are within the limit now"
