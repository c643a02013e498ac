"""Start-up cost and the one-way import rule (cli -> report/store/evolve -> ... -> spec)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

HEAVY = ("torch", "mujoco", "dm_control", "matplotlib", "ribs")

# A package may import only packages of a LOWER rank (or itself).
RANK = {
    "spec": 0,
    "design": 1,
    "optim": 2,
    "sim": 2,
    "backends": 3,  # runs the simulator
    "store": 3,
    "evolve": 4,  # drives optimisers through a backend
    "report": 4,
    "runs": 4.5,  # orchestration: evolve + backends + store, for the CLI and other entry points
    "cli": 5,
}


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["--help"], ["validate", "--help"], ["--version"]])
def test_help_imports_no_heavy_library(argv: list[str]) -> None:
    code = (
        "import sys\n"
        "from roachevo.cli.app import app\n"
        f"sys.argv = ['roachevo', *{argv!r}]\n"
        "try:\n    app()\nexcept SystemExit:\n    pass\n"
        f"print('HEAVY=' + ','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    [marker] = [line for line in out.stdout.splitlines() if line.startswith("HEAVY=")]
    assert marker == "HEAVY=", f"roachevo {' '.join(argv)} imported {marker[6:]}"


def _imports(path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def test_imports_point_one_way() -> None:
    bad = []
    for path in sorted((ROOT / "roachevo").rglob("*.py")):
        parts = path.relative_to(ROOT / "roachevo").parts
        if len(parts) < 2 or parts[0] not in RANK:
            continue
        own = parts[0]
        for name in _imports(path):
            pieces = name.split(".")
            if pieces[0] != "roachevo" or len(pieces) < 2 or pieces[1] not in RANK:
                continue
            other = pieces[1]
            if other != own and RANK[other] >= RANK[own]:
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


def _module(path: Path) -> tuple[str, bool]:
    """The dotted name of a file under ROOT, and whether it is a package's __init__."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    package = parts[-1] == "__init__"
    return ".".join(parts[:-1] if package else parts), package


def _called(call: ast.Call) -> str | None:
    func = call.func
    return func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)


def _imported(name: str, package: bool, tree: ast.AST, known: set[str]) -> set[str]:
    """The modules of ``known`` that module ``name`` imports anywhere (in a function, under
    TYPE_CHECKING, relative, or by a literal passed to ``import_module``)."""
    here = name if package else name.rpartition(".")[0]

    def resolve(target: str, level: int) -> str:
        if level:
            base = here.split(".")[: len(here.split(".")) - level + 1]
            return ".".join([*base, target] if target else base)
        return target

    wanted: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            wanted += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = resolve(node.module or "", node.level)
            wanted += [f"{base}.{a.name}" for a in node.names]  # a module, or a name in base
        elif isinstance(node, ast.Call) and _called(node) == "import_module" and node.args:
            arg = node.args[0]  # an absolute name: what roachevo passes
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                wanted.append(arg.value)
    found = set()
    for target in wanted:
        while target and target not in known:  # a name imported from a module: the module
            target = target.rpartition(".")[0]
        if target and target != name:
            found.add(target)
    return found


def import_graph(sources: dict[Path, str]) -> dict[str, set[str]]:
    """Module -> the project modules it imports, from each file's text."""
    modules = {path: _module(path) for path in sources}
    known = {name for name, _ in modules.values()}
    return {
        name: _imported(name, package, ast.parse(sources[path]), known)
        for path, (name, package) in modules.items()
    }


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = [start]
    while todo:
        for nxt in graph[todo.pop()] - seen:
            seen.add(nxt)
            todo.append(nxt)
    return seen


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle ``[a, b, ..., a]`` through each group of modules that import each other,
    directly or not (a strongly connected component), in sorted order."""
    reach = {name: _reachable(graph, name) for name in graph}
    cycles: list[list[str]] = []
    done: set[str] = set()
    for name in sorted(graph):
        if name in done or name not in reach[name]:
            continue
        group = {other for other in reach[name] if name in reach[other]}
        done |= group
        cycles.append(_cycle_in(group, graph))
    return cycles


def _cycle_in(group: set[str], graph: dict[str, set[str]]) -> list[str]:
    """A shortest cycle from the group's first module back to it, within the group."""
    start = min(group)
    paths = {start: [start]}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for nxt in sorted(graph[node] & group):
            if nxt == start:
                return [*paths[node], start]
            if nxt not in paths:
                paths[nxt] = [*paths[node], nxt]
                queue.append(nxt)
    raise AssertionError(f"no cycle in {sorted(group)}")


def test_no_import_circles_inside_roachevo() -> None:
    sources = {p: p.read_text(encoding="utf-8") for p in sorted((ROOT / "roachevo").rglob("*.py"))}
    cycles = import_cycles(import_graph(sources))
    assert not cycles, "import circles (move the shared part to a module of its own):\n" + (
        "\n".join(" -> ".join(c) for c in cycles)
    )


def test_the_circle_check_finds_circles_of_every_kind() -> None:
    """A lazy import, a TYPE_CHECKING one, a relative one and a literal import_module each
    close a circle; a package's __init__ importing its own modules does not."""
    files = {
        "p/__init__.py": "from .a import x\n",
        "p/a.py": "def f():\n    from p.b import y\n",
        "p/b.py": "import importlib\nimportlib.import_module('p.a')\n",
        "p/c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import d\n",
        "p/d.py": "from .c import z\n",
        "p/e.py": "import p.a\nfrom importlib import import_module\nimport_module('p.c')\n",
    }
    graph = import_graph({ROOT / name: text for name, text in files.items()})
    assert graph["p"] == {"p.a"} and graph["p.e"] == {"p.a", "p.c"}
    assert import_cycles(graph) == [["p.a", "p.b", "p.a"], ["p.c", "p.d", "p.c"]]


def test_top_level_modules_import_no_package_of_roachevo() -> None:
    """roachevo/seeding.py, stats.py, paired.py, errors.py, ... sit below every package (spec
    included), so each package may import them: they import no package of roachevo, only
    each other (paired.py builds on stats.py; the circle test forbids circles)."""
    top = {p.stem for p in (ROOT / "roachevo").glob("*.py")}
    for path in sorted((ROOT / "roachevo").glob("*.py")):
        if path.stem in ("__init__", "__main__"):
            continue
        ours = {n for n in _imports(path) if n.split(".")[0] == "roachevo"}
        packages = {n for n in ours if n == "roachevo" or n.split(".")[1] not in top}
        assert not packages, f"{path.name} imports {sorted(packages)}"


def test_spec_imports_neither_torch_nor_mujoco() -> None:
    for path in (ROOT / "roachevo" / "spec").rglob("*.py"):
        heavy = {n for n in _imports(path) if n.split(".")[0] in HEAVY}
        assert not heavy, f"{path.name} imports {heavy}"


def test_optim_never_imports_the_simulator() -> None:
    for path in (ROOT / "roachevo" / "optim").rglob("*.py"):
        names = _imports(path)
        assert not {n for n in names if n.startswith("roachevo.sim") or n.startswith("mujoco")}


@pytest.mark.slow
def test_optimisers_load_their_heavy_libraries_only_when_used() -> None:
    code = (
        "import sys\n"
        "from roachevo.optim import SearchSpace, create\n"
        "from roachevo.spec.run import HillClimbOptions\n"
        "create(SearchSpace(4, (3, 4)), HillClimbOptions(), 0)\n"
        "print('HEAVY=' + ','.join(m for m in ('torch', 'cma') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY=\n" in out.stdout + "\n"
