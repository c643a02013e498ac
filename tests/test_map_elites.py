"""MAP-Elites (pyribs): cells, elites, failures, replayed state and spec options."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from pydantic import TypeAdapter

from roachevo.design.genome import Genome, reflect
from roachevo.optim import CellAxis, SearchSpace, create
from roachevo.optim.map_elites import MapElites
from roachevo.spec import run as run_spec
from roachevo.spec.errors import SpecError
from roachevo.spec.loader import load_text

# Two continuous genes and one categorical gene of 3 choices; cells: the choice (3) x the
# first continuous gene in 4 bins = 12 cells.
SPACE = SearchSpace(2, (3,), cells=(CellAxis(2, 3), CellAxis(0, 4)))
CANDIDATE = Genome(np.array([0.1, 0.9]), (0,))
ADAPTER: TypeAdapter[Any] = TypeAdapter(run_spec.Optimiser)


def options(**values: Any) -> Any:
    return ADAPTER.validate_python({"kind": "map_elites", "population": 12, **values})


def objective(genome: Genome) -> float:
    """Distance of the second gene to 0.3, plus a cost per choice: every cell has a best."""
    return abs(float(reflect(genome.cont)[1]) - 0.3) + 0.1 * genome.cat[0]


def failing(genome: Genome) -> float:
    """The objective, failing (inf) where the second gene is above 0.8."""
    return math.inf if reflect(genome.cont)[1] > 0.8 else objective(genome)


def cell(genome: Genome) -> tuple[int, int]:
    """The genome's cell by the atlas's rule: (choice, floor(r * bins) clipped)."""
    return genome.cat[0], min(math.floor(float(reflect(genome.cont)[0]) * 4), 3)


def drive(opt: MapElites, iterations: int, fn: Any = objective) -> list[tuple[Genome, float]]:
    """ask/tell ``iterations`` times; every told (genome, value)."""
    told = []
    for _ in range(iterations):
        genomes = opt.ask()
        values = [fn(g) for g in genomes]
        opt.tell(genomes, values)
        told += list(zip(genomes, values, strict=True))
    return told


def test_cells_fill_and_each_elite_is_the_best_told_in_its_cell() -> None:
    opt = create(SPACE, options(), 0)
    assert isinstance(opt, MapElites) and opt.elites() == []
    opt.start(CANDIDATE)
    told = drive(opt, 15, failing)
    best: dict[tuple[int, int], float] = {}
    for genome, value in told:
        if math.isfinite(value):
            best[cell(genome)] = min(value, best.get(cell(genome), math.inf))
    elites = opt.elites()
    cells = [cell(g) for g, _ in elites]
    assert len(set(cells)) == len(cells) >= 10  # one elite per cell, most of the 12 filled
    assert {c: v for c, (_, v) in zip(cells, elites, strict=True)} == best
    assert all(v == objective(g) for g, v in elites)  # no failure is an elite
    assert opt.best()[1] == min(best.values())


def test_default_cells_are_the_categorical_genes() -> None:
    opt = create(SearchSpace(2, (3, 2)), options(), 1)
    opt.start(Genome(np.array([0.5, 0.5]), (0, 0)))
    drive(opt, 6)
    assert len({g.cat for g, _ in opt.elites()}) == len(opt.elites()) == 6


def test_failures_never_enter_the_archive_and_a_restart_keeps_it() -> None:
    opt = create(SPACE, options(), 2)
    opt.start(CANDIDATE)
    drive(opt, 1, lambda g: math.inf)  # all failed, empty archive: a fresh epoch
    assert opt.elites() == [] and len(opt.epochs) == 2
    drive(opt, 3)
    elites = opt.elites()
    drive(opt, 2, lambda g: math.inf)  # all failed, archive kept as it was
    assert opt.elites() == elites
    opt.start(elites[0][0])  # restart per_generation: new emitters, same archive
    assert opt.elites() == elites and len(opt.epochs) == 3


@pytest.mark.parametrize("emitter", ["iso_line", "cma_me"])
def test_state_round_trips_exactly_through_json(emitter: str) -> None:
    opts = options(emitter=emitter, emitters=2)
    reference = create(SPACE, opts, 3)
    resumed = create(SPACE, opts, 3)
    for opt in (reference, resumed):
        opt.start(CANDIDATE)
        drive(opt, 1, lambda g: math.inf)
        drive(opt, 4, failing)
        opt.start(opt.best()[0])
        drive(opt, 2, failing)
    state = json.loads(json.dumps(resumed.state_dict()))  # JSON only: no pickles
    resumed = create(SPACE, opts, 99)
    resumed.load_state_dict(state)
    assert resumed.elites() == reference.elites()
    for _ in range(4):
        asked = reference.ask()
        assert resumed.ask() == asked
        values = [failing(g) for g in asked]
        reference.tell(asked, values)
        resumed.tell(asked, values)
    assert resumed.elites() == reference.elites()
    assert resumed.best() == reference.best()


def test_replay_detects_a_tampered_history() -> None:
    opt = create(SPACE, options(), 4)
    opt.start(CANDIDATE)
    drive(opt, 3)
    state = opt.state_dict()
    assert set(state["algorithm"]) == {"archive_seed", "epochs"}
    state["algorithm"]["epochs"][0]["asked"][1][0][0] += 1e-3  # not what the seeds give
    with pytest.raises(RuntimeError, match="replay diverged"):
        create(SPACE, options(), 4).load_state_dict(state)


def test_cell_axes_must_fit_the_genome() -> None:
    with pytest.raises(ValueError, match="needs bins = 3"):
        create(SearchSpace(2, (3,), cells=(CellAxis(2, 4),)), options(), 0)
    with pytest.raises(ValueError, match="outside the genome"):
        create(SearchSpace(2, (3,), cells=(CellAxis(3, 2),)), options(), 0)


def problems(text: str) -> list[str]:
    with pytest.raises(SpecError) as info:
        load_text(text, "t.yaml")
    return [str(p) for p in info.value.problems]


def test_population_must_divide_among_emitters_located() -> None:
    [line] = problems("optimiser:\n  kind: map_elites\n  population: 10\n  emitters: 3\n")
    assert line.startswith("optimiser.emitters (line 4, column 13): population (10) must be")
    [line] = problems("optimiser:\n  kind: map_elites\n  emitter: cma_me\n  population: 1\n")
    assert "cma_me needs at least 2 designs per emitter" in line
    assert run_spec.RESTART_DEFAULTS["map_elites"] == "never"


def test_importing_the_module_does_not_import_ribs() -> None:
    code = "import sys, roachevo.optim.map_elites; print('ribs' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
