"""Run a study: every grid point's run, one after another, on one shared worker pool.

Layout of ``OUTPUT/NAME`` (:func:`study_dir`)::

    study.yaml       the study file as last run (its text, verbatim)
    study.json       the plan and how each run stands, the wall time of every session
    runs/GROUP/RUN   one run directory per grid point (GROUP = SCENARIO-LEVEL...: its seeds)
    transfer.json    the final designs of each group re-evaluated on its transfer scenario
    report/          tables and figures per scenario (``roachevo compare OUTPUT/NAME``)

Crash safety comes from the runs: a run directory appears atomically, a finished run is
skipped, an interrupted or killed one resumes from its last checkpoint (the rows equal an
uninterrupted run's, :mod:`roachevo.runs.runner`), so rerunning the study after a SIGKILL or
SIGTERM ends with the same rows as a study never stopped. A run whose stored spec differs from
what the study now makes is a conflict, reported before anything runs: a changed study never
silently mixes old and new runs. ``transfer.json`` is written atomically once every run of
its groups is finished, and only then.

Workers: every backend switches scenario between runs (``Backend.use``), so one pool (one Ray
instance and its actors) serves the whole study; a run asking for another backend kind gets a
new one.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from roachevo.backends.base import Backend
from roachevo.backends.registry import make_backend
from roachevo.evolve.validation import Candidate, validate
from roachevo.report.summary import design_from_run
from roachevo.runs.reference import resolve_reference
from roachevo.runs.runner import Outcome, _resume, _start
from roachevo.spec.loader import LoadedSpec, spec_hash
from roachevo.spec.model import Spec
from roachevo.spec.search import ObjectiveTerm, ParetoObjective, WeightedObjective
from roachevo.spec.study import LoadedStudy, StudyRun, Transfer
from roachevo.store import RunDir, StoreError, is_run_dir
from roachevo.store.manifest import atomic_write, utc_now

STUDY_FORMAT = "roachevo-study/1"
TRANSFER_FORMAT = "roachevo-transfer/1"
DETERMINISTIC_EPISODES = 1
VARIED_EPISODES = 32  # a transfer's held-out episodes on a scenario whose conditions vary


@dataclass(frozen=True)
class PlannedRun:
    """A grid point and how it stands on disk."""

    run: StudyRun
    path: Path
    state: str  # new | resume | finished | conflict
    done: int  # generations done
    episodes: int  # episodes of the whole run (search, references, validation)
    remaining: int  # episodes still to run
    message: str = ""


@dataclass
class StudyOutcome:
    """How a study ended: the runs' outcomes, in plan order, and the transfer file."""

    outcomes: list[Outcome] = field(default_factory=list)
    transfer: Path | None = None

    @property
    def exit_code(self) -> int:
        return next((o.exit_code for o in self.outcomes if o.status != "finished"), 0)

    @property
    def status(self) -> str:
        return next((o.status for o in self.outcomes if o.status != "finished"), "finished")


def study_dir(loaded: LoadedStudy) -> Path:
    return Path(loaded.study.output) / loaded.study.name


def run_path(loaded: LoadedStudy, run: StudyRun) -> Path:
    return study_dir(loaded) / "runs" / run.group / run.name


def episode_count(spec: Spec, done: int = 0) -> int:
    """Episodes a run still needs after ``done`` generations: per generation its designs and
    the standard leg, the initial design once, then held-out validation (if any)."""
    per_generation = spec.optimiser.population * spec.optimiser.iterations + 1
    generations = spec.evolution.generations
    search = ((generations - done) * per_generation + (done == 0)) * spec.evaluation.episodes
    held_out = spec.validation.episodes if spec.episodes_vary else min(spec.validation.episodes, 1)
    return max(search, 0) + (spec.validation.top_k + 1) * held_out


def plan(loaded: LoadedStudy) -> list[PlannedRun]:
    """Every run of the study with its state on disk."""
    return [_planned(loaded, run) for run in loaded.runs]


def _planned(loaded: LoadedStudy, run: StudyRun) -> PlannedRun:
    path = run_path(loaded, run)
    spec = run.loaded.spec
    total = episode_count(spec)
    if not path.exists():
        return PlannedRun(run, path, "new", 0, total, total)
    if not is_run_dir(path):
        return PlannedRun(run, path, "conflict", 0, total, total, "exists, not a run directory")
    stored = RunDir.open(path)
    if not _same_spec(stored.loaded_spec().spec, spec):
        message = "its stored spec differs from the study's (the study file changed)"
        return PlannedRun(run, path, "conflict", 0, total, total, message)
    manifest = stored.manifest()
    done = int(manifest.get("generations_done") or 0)
    if manifest.get("status") == "finished":
        return PlannedRun(run, path, "finished", done, total, 0)
    return PlannedRun(run, path, "resume", done, total, episode_count(spec, done))


def _same_spec(stored: Spec, planned: Spec) -> bool:
    """Equal specs, a pareto reference point the run resolved itself included."""
    theirs, mine = stored.objective, planned.objective
    pending = isinstance(mine, ParetoObjective) and mine.reference is None
    if pending and isinstance(theirs, ParetoObjective):
        objective = mine.model_copy(update={"reference": theirs.reference})
        planned = planned.model_copy(update={"objective": objective})
    return spec_hash(stored) == spec_hash(planned)


def conflicts(planned: list[PlannedRun]) -> list[str]:
    """One line per run that cannot be continued."""
    return [f"{p.path}: {p.message}" for p in planned if p.state == "conflict"]


def measure_costs(loaded: LoadedStudy) -> dict[str, float]:
    """Seconds per bare episode of each scenario (the standard leg, this process, after one
    warm-up episode): a rough cost per episode of a run, whose designs are cheaper (flipped,
    infeasible) or dearer than the standard leg, and which adds the optimiser and process
    hand-offs."""
    from roachevo.design.genome import design_from_tip
    from roachevo.sim.episode import Scenario, run_episode

    costs: dict[str, float] = {}
    for run in loaded.runs:
        if run.scenario in costs:
            continue
        spec = run.loaded.spec
        if isinstance(spec.objective, ParetoObjective):  # its reference is measured later
            terms = [ObjectiveTerm(metric=m, weight=1.0) for m in spec.objective.metrics]
            spec = spec.model_copy(update={"objective": WeightedObjective(terms=terms)})
        scenario = Scenario.from_spec(spec)
        standard = design_from_tip(spec.robot.standard_tip)
        run_episode(scenario, standard, 0)
        start = time.perf_counter()
        for seed in (1, 2):
            run_episode(scenario, standard, seed)
        costs[run.scenario] = (time.perf_counter() - start) / 2
    return costs


def observed_costs(planned: list[PlannedRun]) -> dict[str, float]:
    """Seconds per episode of each scenario's finished runs of this study, as they ran
    (wall time of their generations over their search episodes); empty when none finished."""
    found: dict[str, list[tuple[float, int]]] = {}
    for p in planned:
        if p.state != "finished":
            continue
        with RunDir.open(p.path).database(readonly=True) as db:
            rows = db.generations()
        wall = sum(r.wall_time for r in rows)
        spec = p.run.loaded.spec
        episodes = episode_count(spec) - episode_count(spec, spec.evolution.generations)
        found.setdefault(p.run.scenario, []).append((wall, episodes))
    return {s: sum(w for w, _ in v) / max(sum(n for _, n in v), 1) for s, v in found.items()}


def run_study(
    loaded: LoadedStudy,
    workers: int | None,
    display: Any,
    command: list[str],
    clock: Callable[[], float] = time.perf_counter,
) -> StudyOutcome:
    """Run every unfinished run of the plan in order, then the transfers; stop at the first
    run that does not finish (interrupted: rerun the study to continue)."""
    planned = plan(loaded)
    problems = conflicts(planned)
    if problems:
        raise StoreError("; ".join(problems))
    root = study_dir(loaded)
    _write_study_files(loaded, root)
    outcome = StudyOutcome()
    session = Session(root, clock, sum(p.state != "finished" for p in planned))
    display.start(planned)
    shared = SharedBackend(workers)
    references: dict[str, LoadedSpec] = {}
    try:
        for p in planned:
            if p.state == "finished":
                outcome.outcomes.append(
                    Outcome(RunDir.open(p.path), "finished", "already finished")
                )
                continue
            spec_loaded = _resolved(p.run.loaded, references)
            result = _one(p, spec_loaded, shared(spec_loaded.spec), display.run(p), command)
            outcome.outcomes.append(result)
            display.finished(p, result)
            session.record(outcome)
            if result.status != "finished":
                return outcome
        if loaded.study.transfer:
            outcome.transfer = write_transfers(loaded, shared)
        return outcome
    finally:
        shared.close()
        session.record(outcome, final=True)


def _resolved(loaded: LoadedSpec, cache: dict[str, LoadedSpec]) -> LoadedSpec:
    """``loaded`` with its pareto reference resolved, measured once per scenario (the point
    does not depend on the seed or name, see :mod:`roachevo.runs.reference`)."""
    objective = loaded.spec.objective
    if not isinstance(objective, ParetoObjective) or objective.reference is not None:
        return loaded
    key = loaded.spec.model_copy(update={"seed": 0, "name": "reference"}).model_dump_json()
    if key not in cache:
        cache[key] = resolve_reference(loaded)
    reference = cache[key].spec.objective
    assert isinstance(reference, ParetoObjective)
    from roachevo.runs.reference import with_reference

    return with_reference(loaded, dict(reference.reference or {}))


class SharedBackend:
    """The study's one backend: called with a spec, it returns the backend switched to that
    spec's scenario (``Backend.use``), or a new one where the old cannot switch (the spec
    asks for another kind), closing the old."""

    def __init__(self, workers: int | None):
        self.workers = workers
        self.backend: Backend | None = None

    def __call__(self, spec: Spec) -> Backend:
        old = self.backend
        if old is not None and old.name == spec.evaluation.backend and old.use(spec):
            return old
        self.close()
        self.backend = make_backend(spec, self.workers)
        return self.backend

    def close(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None


def _one(
    p: PlannedRun, loaded: LoadedSpec, backend: Backend, display: Any, command: list[str]
) -> Outcome:
    if p.state == "new":
        return _start(loaded, p.path.parent, backend, display, command)
    return _resume(RunDir.open(p.path), None, backend, display)


def _write_study_files(loaded: LoadedStudy, root: Path) -> None:
    try:
        (root / "runs").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"{root}: cannot create the study directory ({exc.strerror})") from None
    atomic_write(root / "study.yaml", loaded.text.encode("utf-8"), what="writing study.yaml")
    status = _read_status(root)
    status.update(
        format=STUDY_FORMAT,
        name=loaded.study.name,
        source=loaded.source,
        runs=[_run_entry(loaded, r) for r in loaded.runs],
    )
    _write_status(root, status)


def _run_entry(loaded: LoadedStudy, run: StudyRun) -> dict[str, Any]:
    return {
        "name": run.name,
        "group": run.group,
        "scenario": run.scenario,
        "levels": dict(run.levels),
        "seed": run.seed,
        "path": str(run_path(loaded, run).relative_to(study_dir(loaded))),
    }


def _read_status(root: Path) -> dict[str, Any]:
    try:
        data = json.loads((root / "study.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"sessions": []}
    return data if isinstance(data, dict) else {"sessions": []}


def _write_status(root: Path, status: dict[str, Any]) -> None:
    text = json.dumps(status, indent=2, allow_nan=False) + "\n"
    atomic_write(root / "study.json", text.encode("utf-8"), what="writing study.json")


class Session:
    """This invocation's entry in ``study.json``'s ``sessions``: written when it starts
    (status ``running``), after every run and at the end, so a SIGKILLed session keeps the
    wall time [s] up to its last finished run. The study's ``wall_time_s`` is the sum over
    sessions."""

    def __init__(self, root: Path, clock: Callable[[], float], todo: int):
        self.root, self.clock, self.todo = root, clock, todo
        self.started = clock()
        status = _read_status(root)
        self.index = len([s for s in status.get("sessions", []) if isinstance(s, dict)])
        self.entry = {
            "started": utc_now(),
            "wall_time_s": 0.0,
            "runs_to_do": todo,
            "runs_ran": 0,
            "status": "running",
        }
        self._write()

    def record(self, outcome: StudyOutcome, final: bool = False) -> None:
        ran = [o for o in outcome.outcomes if o.message != "already finished"]
        self.entry.update(wall_time_s=round(self.clock() - self.started, 3), runs_ran=len(ran))
        if final:
            self.entry["status"] = outcome.status
        self._write()

    def _write(self) -> None:
        status = _read_status(self.root)
        sessions = [s for s in status.get("sessions", []) if isinstance(s, dict)]
        sessions = [*sessions[: self.index], dict(self.entry)]
        status["sessions"] = sessions
        status["wall_time_s"] = round(sum(float(s.get("wall_time_s", 0)) for s in sessions), 3)
        with contextlib.suppress(StoreError):  # the runs are safe; only this record is lost
            _write_status(self.root, status)


def write_transfers(loaded: LoadedStudy, backend_for: Callable[[Spec], Backend]) -> Path:
    """Evaluate each transfer's groups' final designs on its test scenario, beside the
    standard leg on the same episodes (``backend_for(spec)``: a backend for that scenario);
    write ``transfer.json`` atomically."""
    entries = []
    for transfer in loaded.study.transfer:
        groups: dict[str, list[StudyRun]] = {}
        for run in loaded.runs:
            if run.scenario == transfer.train:
                groups.setdefault(run.group, []).append(run)
        for runs in groups.values():
            entries.append(transfer_group(loaded, transfer, runs, backend_for))
    path = study_dir(loaded) / "transfer.json"
    data = {"format": TRANSFER_FORMAT, "transfers": entries}
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    atomic_write(path, text.encode("utf-8"), what="writing transfer.json")
    return path


def transfer_group(
    loaded: LoadedStudy,
    transfer: Transfer,
    runs: list[StudyRun],
    backend_for: Callable[[Spec], Backend],
) -> dict[str, Any]:
    """One transfer entry: the final designs of ``runs`` (one group's seeds, each run
    finished) on the test scenario with the first run's levels and seed, and the standard
    leg on the same episodes. A run whose search found no working design has no final
    design: its row says so and is left out of the counts."""
    test = loaded.transferred(runs[0], transfer.test).spec
    n = transfer.episodes or (VARIED_EPISODES if test.episodes_vary else DETERMINISTIC_EPISODES)
    finals: dict[str, Candidate | str] = {}
    for r in runs:
        try:
            finals[r.name] = Candidate(design_from_run(run_path(loaded, r)), "search")
        except StoreError as exc:
            finals[r.name] = str(exc)
    candidates = [c for c in finals.values() if isinstance(c, Candidate)]
    result = validate(test, backend_for(test), candidates, n)
    return _transfer_entry(transfer.train, transfer.test, runs, finals, result)


def _transfer_entry(
    train: str,
    test: str,
    runs: list[StudyRun],
    finals: dict[str, Candidate | str],
    result: dict[str, Any],
) -> dict[str, Any]:
    designs = iter(result["designs"][:-1])
    standard = result["designs"][-1]
    rows: list[dict[str, Any]] = []
    for run in runs:
        row: dict[str, Any] = {
            "run": run.name,
            "seed": run.seed,
            "design": None,
            "objective": None,
            "ci": None,
            "failures": 0,
            "metrics": {},
            "minus_standard": None,
            "vs_standard": None,
            "failure": None,
        }
        final = finals[run.name]
        if not isinstance(final, Candidate):
            rows.append({**row, "failure": final})
            continue
        entry = next(designs)
        row.update(
            {
                k: entry[k]
                for k in ("design", "objective", "ci", "failures", "metrics", "vs_standard")
            }
        )
        if entry["objective"] is not None and standard["objective"] is not None:
            row["minus_standard"] = entry["objective"] - standard["objective"]
        rows.append(row)
    finite = [r["minus_standard"] for r in rows if r["minus_standard"] is not None]
    return {
        "train": train,
        "test": test,
        "group": runs[0].group,
        "levels": dict(runs[0].levels),
        "episodes": result["episodes"],
        "seeds": result["seeds"],
        "varies": result["varies"],
        "standard": {k: standard[k] for k in ("objective", "ci", "metrics", "failures")},
        "runs": rows,
        "beats_standard": sum(d < 0 for d in finite),
        "median_minus_standard": _median(finite),
    }


def _median(values: list[float]) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    mid = len(ordered) // 2
    return ordered[mid] if len(ordered) % 2 else (ordered[mid - 1] + ordered[mid]) / 2


def estimate(
    planned: list[PlannedRun], observed: dict[str, float], bare: dict[str, float], workers: int
) -> float:
    """Wall seconds to finish the plan: each run's remaining episodes times its scenario's
    observed wall seconds per episode in this study, or else its bare episode cost divided by
    ``workers`` (then rough)."""
    seconds = 0.0
    for p in planned:
        if p.run.scenario in observed:
            seconds += p.remaining * observed[p.run.scenario]
        else:
            seconds += p.remaining * bare.get(p.run.scenario, math.nan) / max(workers, 1)
    return seconds
