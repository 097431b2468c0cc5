"""Primitives per second of the kinematic arena, and interpreter ticks per second.

    python benchmarks/kinematic_speed.py [--primitives 50000]

The interpreter figure replays the percepts recorded from a kinematic run of
tasks/pbig_charging.yaml through ``Interpreter.evaluate`` plus the AP step, so
the world's cost is excluded.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ethobt import Interpreter, load_task
from ethobt.dsl.world import TABLE2_PRIMITIVES
from ethobt.engine.observers import EachTick
from ethobt.sims.kinematic import KinematicWorld

ROOT = Path(__file__).resolve().parent.parent


def world_rate(n: int) -> float:
    world = KinematicWorld(motion_noise=0.05, sensor_noise=0.02)
    names = list(TABLE2_PRIMITIVES)
    world.reset(seed=0)
    t0 = time.perf_counter()
    for i in range(n):
        p = world.act(names[(i * 7) % len(names)])
        if p["out_of_arena"]:
            world.reset()
    return n / (time.perf_counter() - t0)


def interpreter_rate(repeats: int) -> tuple[float, int]:
    task = load_task(ROOT / "tasks" / "pbig_charging.yaml").task
    interp = Interpreter(task)
    recorded: list[dict[str, float | bool]] = []
    interp.run(
        KinematicWorld(primitives=task.primitive_table()),
        observers=[EachTick(lambda r: recorded.append(dict(r.percepts)))],
    )
    t0 = time.perf_counter()
    for _ in range(repeats):
        for p in recorded:
            ev = interp.evaluate(p)
            sbm = interp.sbms[ev.sbm]
            if ev.dbm is not None:
                interp.patterns[sbm.dbm_aps[ev.dbm]].step(p)
    ticks = repeats * len(recorded)
    return ticks / (time.perf_counter() - t0), len(recorded)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--primitives", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    rate = world_rate(args.primitives)
    print(f"kinematic world: {rate:,.0f} primitives/s ({1e6 / rate:.1f} us each)")
    ticks, length = interpreter_rate(args.repeats)
    print(
        f"interpreter on pbig_charging.yaml ({length} recorded ticks x {args.repeats}): "
        f"{ticks:,.0f} ticks/s ({1e6 / ticks:.1f} us per tick)"
    )


if __name__ == "__main__":
    main()
