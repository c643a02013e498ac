"""Benchmark: where the time of one evaluation episode goes.

For the standard leg on each ``--spec`` (the example's scenario; ``--substeps N`` overrides
its physics steps per control step) it times, best of ``--repeats``, interleaved:

- ``episode``: ``roachevo.sim.episode.run_episode``, everything included (the baseline);
- ``compile``: building the model (``Scenario.build``: MJCF text, compilation, heightfield);
- ``closed loop``: ``simulate``, the per-control-step loop, split into
  ``physics`` (``mujoco.rollout`` replaying in C, from the same initial state, the exact hip
  controls the loop applied: MuJoCo's ``mj_step`` alone, also per physics step),
  ``initial state`` (``initial_state`` + ``reset_data``) and ``Python`` (the rest: torso pose,
  steering controller, gait, recording, stability checks; also per control step);
- ``metrics``: the path-frame metrics of the recording (``episode_metrics``);
- ``other``: the episode minus all of the above (objective, bookkeeping; noise).

Each part is printed as its share of the episode measured in the same run. Run from the
repository root::

    python bench/breakdown.py [--spec hilly-straight flat-straight] [--repeats 7] [--substeps 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from evaluate import load_scenario  # noqa: E402


def _timed(fn, *args) -> float:
    start = time.perf_counter()
    fn(*args)
    return time.perf_counter() - start


def study(name: str, repeats: int, substeps: int | None) -> None:
    import mujoco
    from mujoco import rollout

    from roachevo.design.genome import design_from_tip
    from roachevo.sim.episode import episode_metrics, run_episode, simulate
    from roachevo.sim.walker import initial_state, reset_data

    sc = load_scenario(f"{name}.yaml", substeps)
    design = design_from_tip(sc.spec.robot.standard_tip)
    walker = sc.build(design)
    rec = simulate(sc, walker, 0)
    gait = walker.gait()
    controls = np.repeat([gait.step(float(u)) for u in rec.steer], walker.substeps, axis=0)
    data = mujoco.MjData(walker.model)
    x0, y0, heading = sc.path.start_pose()

    def start() -> float:
        return _timed(
            lambda: reset_data(
                walker, data, initial_state(walker, 0, (x0, y0), heading, scratch=data)
            )
        )

    def physics() -> float:  # the rollout alone, from the episode's initial state
        state = initial_state(walker, 0, (x0, y0), heading, scratch=data)
        return _timed(rollout.rollout, walker.model, data, state, controls)

    jobs = {  # part -> a call that returns its time [s]
        "episode": lambda: _timed(run_episode, sc, design, 0),
        "compile": lambda: _timed(sc.build, design),
        "closed loop": lambda: _timed(simulate, sc, walker, 0),
        "initial state": start,
        "physics": physics,
        "metrics": lambda: _timed(episode_metrics, sc, walker, rec),
    }
    for job in jobs.values():  # first calls pay one-off costs
        job()
    best = {part: np.inf for part in jobs}
    for _ in range(repeats):  # interleaved, so drift hits every part alike
        for part, job in jobs.items():
            best[part] = min(best[part], job())
    python = best["closed loop"] - best["physics"] - best["initial state"]
    rows = {
        "compile": best["compile"],
        "closed loop": best["closed loop"],
        "  physics": best["physics"],
        "  initial state": best["initial state"],
        "  Python": python,
        "metrics": best["metrics"],
        "other": best["episode"] - best["compile"] - best["closed loop"] - best["metrics"],
    }
    episode = best["episode"]
    print(
        f"\n{name}, physics step {sc.physics_timestep * 1e3:g} ms x {sc.substeps}, "
        f"{sc.steps} control steps: episode {episode * 1e3:.1f} ms (best of {repeats})"
    )
    for part, seconds in rows.items():
        per = ""
        if part == "  physics":
            per = f"{seconds / (sc.steps * sc.substeps) * 1e6:6.1f} us per physics step"
        elif part == "  Python":
            per = f"{seconds / sc.steps * 1e6:6.1f} us per control step"
        print(f"  {part:16} {seconds * 1e3:>7.2f} ms {seconds / episode:>6.1%}  {per}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", nargs="+", default=["hilly-straight", "flat-straight"])
    parser.add_argument("--repeats", type=int, default=7, help="best of N timings")
    parser.add_argument("--substeps", type=int, help="physics steps per control step")
    args = parser.parse_args()
    for name in args.spec:
        study(name, args.repeats, args.substeps)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
