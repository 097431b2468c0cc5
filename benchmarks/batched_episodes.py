"""Where batched experiments pay: N greedy episodes one at a time against one batch.

    python benchmarks/batched_episodes.py [--agents 1 16 32 128 512] [--task tasks/pbig_learn.yaml]
    python benchmarks/batched_episodes.py --learn 128 512

For each N, N episodes of the task (world seeds 0..N-1, the world's starts in turn) run
through ``Interpreter.run`` one after another, then as one batch through
``ethobt.learning.batched.run_many`` (every episode batched: ``MIN_BATCH`` set to 1). The
results must be equal (checked); printed are the microseconds per agent-tick of each and
their ratio, which says from how many agents of one task a batch is worth its tick
(``MIN_BATCH``, docs/scaling.md "Batched experiments").

``--learn N ...``: N learning jobs instead, each one of ``asm_tables.py``'s Table 3 (SPRL
learns ``turn`` for 10 trials from one start, then runs it greedily; seeds 0..N/2-1, both
starts), one after another, then as ``map_jobs`` (every episode batched). Their results must
be equal; printed are the CPU seconds of each (this process, all its threads) and the ratio.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ethobt.sims  # noqa: E402
from ethobt.dsl.loading import load_task  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.settings import RunSettings  # noqa: E402
from ethobt.learning import batched  # noqa: E402
from ethobt.learning.batch_lane import Request  # noqa: E402
from ethobt.learning.verify import world_starts  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 16, 32, 128, 512])
    parser.add_argument("--task", type=Path, default=ROOT / "tasks" / "pbig_learn.yaml")
    parser.add_argument("--learn", type=int, nargs="+", help="N learning jobs instead")
    args = parser.parse_args()
    if args.learn:
        return learning_jobs(args.learn)
    loaded = load_task(args.task)
    spec = loaded.task.world
    world = ethobt.sims.make_world(
        spec.backend, primitives=loaded.task.primitive_table(), seed=0, **spec.params
    )
    marked = batched.batchable(world, RunSettings.resolve(loaded.task))
    interp = Interpreter(loaded.task, args.task.parent)
    starts = world_starts(loaded.task)
    batched.MIN_BATCH = 1
    for n in args.agents:
        asks = [(seed, starts[seed % len(starts)]) for seed in range(n)]
        clock = time.perf_counter()
        one = [interp.run(world, seed=seed, start=start) for seed, start in asks]
        alone = time.perf_counter() - clock
        clock = time.perf_counter()
        many = batched.run_many([Request(interp, marked, seed, start) for seed, start in asks])
        together = time.perf_counter() - clock
        if [repr(r) for r in one] != [repr(r) for r in many]:
            raise SystemExit(f"N = {n}: the batch differs from the single runs")
        ticks = sum(r.steps + 1 for r in one)
        print(
            f"N = {n:5d}: {ticks:7d} agent-ticks; one at a time {1e6 * alone / ticks:6.0f} us, "
            f"batched {1e6 * together / ticks:6.0f} us per agent-tick; "
            f"ratio {alone / together:.2f}",
            flush=True,
        )


def learning_jobs(sizes: list[int]) -> None:
    """N of ``asm_tables.py``'s Table 3 jobs one at a time, then batched (see the docstring)."""
    from benchmarks.asm_tables import STARTS, table3_job

    batched.MIN_BATCH = 1
    for n in sizes:
        jobs = [("paper", "sprl", k // 2, STARTS[k % 2], "turn") for k in range(n)]
        clock = time.process_time()
        one = [table3_job(job) for job in jobs]
        alone = time.process_time() - clock
        clock = time.process_time()
        many = batched.map_jobs(table3_job, jobs)
        together = time.process_time() - clock
        if repr(one) != repr(many):
            raise SystemExit(f"N = {n}: the batched jobs differ from the single ones")
        print(
            f"N = {n:5d} learning jobs: one at a time {alone:6.1f} s CPU, batched "
            f"{together:6.1f} s CPU; ratio {alone / together:.2f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
