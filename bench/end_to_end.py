"""Benchmark: a whole ``roachevo run`` against the C floor of its own episodes.

1. A whole ``roachevo run`` on 2 workers (process backend), in a fresh process, everything
   included: imports, worker start-up, the optimiser, the database, checkpoints, the summary.
   Held-out validation is switched off (``validation.episodes=0``), so every episode the run
   simulates is a row of its database.
2. The C floor of exactly that workload: every episode of every simulated evaluation in the
   run's database (the standard and initial designs included), rebuilt and replayed in C with
   ``mujoco.rollout`` from its own initial state with the hip controls roachevo applied
   (recorded first, outside the timing), as many steps as the run simulated (an episode that
   failed stopped early there too), on a pool of 2 worker processes, compilation included.
   Best of ``--repeats``.

It prints the run's wall time and the floor's, their ratio (floor time / run time: the run's
rate as a fraction of the floor's; goal >= 0.8x at G = 8 on flat and on hills), the time to
the run's first finished batch of evaluations (see ``bench/run.py``), and the peak memory of
the run's main process. A second table says where the run's wall time goes:

- ``start-up``: until the first batch was handed to the database, less that batch's share of
  the episodes below (imports, worker start-up, spec, run directory, optimiser);
- ``episodes``: the workers' own time in the run's episodes (the rows' ``wall_time``, summed,
  divided by the workers), split into ``physics`` (the C floor) and ``Python`` (the rest: the
  per-step controller, gait, recording, metrics, model building);
- ``rest``: the main process between batches and the workers' idle time at each batch's end
  (the optimiser, the database and checkpoints, the barrier), and shutting down.

Run from the repository root::

    python bench/end_to_end.py [--generations 8] [--repeats 3] [--steps 0]

``--steps N`` shortens every episode to N control steps (a smoke test; the ratio quoted is at
the specs' own episodes).
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import run as whole

ROOT = Path(__file__).resolve().parents[1]

SPECS = {"flat": "flat-straight.yaml", "hills": "hilly-straight.yaml"}


@functools.cache
def _scenario(run_dir: str):
    from roachevo.sim.scenario import Scenario
    from roachevo.store import RunDir

    return Scenario.from_spec(RunDir.open(run_dir).loaded_spec().spec)


def _record(args: tuple) -> tuple[np.ndarray, np.ndarray]:
    """(initial state, hip controls per physics step) of one episode, as roachevo ran it."""
    from roachevo.design.record import Design
    from roachevo.sim import conditions
    from roachevo.sim.episode import run_episode, start_state

    run_dir, design_dict, seed = args
    import mujoco

    base = _scenario(run_dir)
    design = Design.from_dict(design_dict)
    result = run_episode(base, design, seed, keep_recording=True)
    scenario, start = conditions.apply(base, conditions.draw(base.conditions, seed))
    walker = scenario.build(design)
    state = start_state(scenario, walker, seed, start, mujoco.MjData(walker.model))
    gait = walker.gait()
    gait.reset(start.gait_phase, start.gait_phase)
    steer = result.recording.steer
    ctrl = np.array([gait.step(float(u)) for u in steer]).reshape(len(steer), -1)
    return state, np.repeat(ctrl, walker.substeps, axis=0)


def _replay(args: tuple) -> int:
    """Build the episode's model and replay its controls in C; the physics steps taken."""
    import mujoco
    from mujoco import rollout

    from roachevo.design.record import Design
    from roachevo.sim import conditions

    run_dir, design_dict, seed, state, controls = args
    base = _scenario(run_dir)
    scenario, _ = conditions.apply(base, conditions.draw(base.conditions, seed))
    walker = scenario.build(Design.from_dict(design_dict))
    rollout.rollout(walker.model, mujoco.MjData(walker.model), state, controls)
    return len(controls)


def episodes_of(run_dir: Path) -> list[tuple[str, dict, int]]:
    """(run, design, seed) of every episode the run simulated (infeasible designs never are)."""
    from roachevo.store import RunDir

    with RunDir.open(run_dir).database(readonly=True) as db:
        rows = db.evaluations()
    return [(str(run_dir), r.design, s) for r in rows if r.feasible for s in r.seeds]


def c_floor_wall(run_dir: Path, repeats: int) -> tuple[float, int]:
    """Best wall time [s] of replaying all the run's episodes on 2 workers, and their count."""
    jobs = episodes_of(run_dir)
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        recorded = pool.map(_record, jobs, chunksize=4)
        replays = [(*job, s, c) for job, (s, c) in zip(jobs, recorded, strict=True)]
        pool.map(_replay, replays[:4], chunksize=1)  # both workers build their scenario first
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            pool.map(_replay, replays, chunksize=1)
            best = min(best, time.perf_counter() - start)
    return best, len(jobs)


def worker_seconds(run_dir: Path) -> tuple[float, float]:
    """The workers' time in every episode of the run, and in its first batch [s]."""
    from roachevo.store import RunDir

    with RunDir.open(run_dir).database(readonly=True) as db:
        rows = db.evaluations()
    first = [r for r in rows if r.generation == 0 and r.iteration == 0]
    return sum(r.wall_time for r in rows), sum(r.wall_time for r in first)


def breakdown(r: dict, floor: float, workers_s: tuple[float, float], workers: int) -> str:
    """One line of the second table: where the run's wall time went (module docstring)."""
    episodes, first = (w / workers for w in workers_s)
    startup = max(0.0, (r["first"] or 0.0) - first)
    rest = r["wall"] - startup - episodes
    parts = [("start-up", startup), ("episodes", episodes), ("physics", floor),
             ("Python", episodes - floor), ("rest", rest)]  # fmt: skip
    return "  ".join(f"{n} {v:6.2f} s {100 * v / r['wall']:3.0f} %" for n, v in parts)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=8, help="generations per run")
    parser.add_argument("--repeats", type=int, default=3, help="best of N floor timings")
    parser.add_argument("--only", choices=sorted(SPECS), help="one scenario only")
    parser.add_argument("--steps", type=int, default=0, help="episode steps (0 = the spec's)")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    print(
        f"{'scenario':8} {'episodes':>8} {'run [s]':>8} {'C floor [s]':>11} {'ratio':>6} "
        f"{'first batch [s]':>15} {'peak MiB':>8}"
    )
    lines: list[str] = []
    for kind, name in SPECS.items():
        if args.only and kind != args.only:
            continue
        with tempfile.TemporaryDirectory() as runs:
            sets = [f"evolution.generations={args.generations}", "validation.episodes=0"]
            sets += [f"episode.steps={args.steps}"] if args.steps else []
            r = whole.one_run(ROOT / "examples" / name, "process", 2, sets, keep=Path(runs))
            floor, n = c_floor_wall(Path(runs) / r["name"], args.repeats)
            lines.append(
                f"  {kind:8} " + breakdown(r, floor, worker_seconds(Path(runs) / r["name"]), 2)
            )
        print(
            f"{kind:8} {n:>8} {r['wall']:>8.2f} {floor:>11.2f} {floor / r['wall']:>5.2f}x "
            f"{r['first']:>15.2f} {r['main_mib']:>8.0f}"
        )
    print("where the run's wall time goes (share of the run's wall time):")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
