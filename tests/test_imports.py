"""Start-up cost and the one-way import rule (cli -> report/store/evolve -> ... -> spec)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from .conftest import ROOT

HEAVY = ("torch", "mujoco", "dm_control", "matplotlib")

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
