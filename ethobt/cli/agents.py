"""``ethobt run TASK --agents N``: N copies of the task, world seeds seed .. seed+N-1, one batch.

The batch is :class:`~ethobt.engine.batch_run.BatchRunner` on the world backend's batched form
(entry-point group ``ethobt.batch_worlds``); agent k's record is what ``ethobt run TASK --seed
SEED+k`` prints (tests/test_many_agents_cli.py). ``--json FILE`` writes one record per agent
in seed order through the one writer.
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ethobt.cli.boundary import about, fail
from ethobt.cli.common import console
from ethobt.dsl import registry

if TYPE_CHECKING:
    from ethobt.dsl.loading import LoadedTask
    from ethobt.engine.observers import RunResult
    from ethobt.engine.settings import RunSettings


def run_agents(
    loaded: LoadedTask, settings: RunSettings, agents: int, json_file: Path | None
) -> bool:
    """Run the batch, print its summary (and write ``json_file``); whether every agent succeeded."""
    from ethobt.engine.batch_run import BATCH_WORLDS, BatchRunner
    from ethobt.engine.interpreter import Interpreter

    kind = BATCH_WORLDS.get(settings.backend)
    if kind is None:
        batched = ", ".join(BATCH_WORLDS.names()) or "none"
        fail(f"--agents: world '{settings.backend}' has no batched form (batched: {batched})")
    start = settings.world_start or registry.world(settings.backend).default_start
    seeds = [settings.world_seed + k for k in range(agents)]
    starts = [start] * agents
    with about(loaded.path):
        world = kind.build(loaded.task.primitive_table(), settings.world_params)
        runner = BatchRunner(
            Interpreter(loaded.task, loaded.path.parent), world, loaded.path.parent
        )
        began = time.perf_counter()
        results = list(runner.run(seeds, starts, settings.max_steps))  # made, and timed
        elapsed = time.perf_counter() - began
    records = [agent_record(seed, start, r) for seed, r in zip(seeds, results, strict=True)]
    if json_file is not None:
        from ethobt.base.fileio import write_atomic

        write_atomic(json_file, json.dumps(records, indent=1) + "\n")
    print_batch(loaded.task.name, results, elapsed)
    return all(r.success for r in results)


def agent_record(seed: int, start: str | None, result: RunResult) -> dict[str, object]:
    """One agent's record: what ``ethobt run --seed SEED`` reports of its run."""
    return {
        "seed": seed,
        "start": start,
        "success": result.success,
        "steps": result.steps,
        "message": result.message,
        "primitives": result.primitives_per_ap(),
    }


def print_batch(task_name: str, results: list[RunResult], elapsed: float) -> None:
    """Success rate, the spread of primitives per run and per AP, and agent-ticks per second."""
    n = len(results)
    steps = [r.steps for r in results]
    wins = sum(r.success for r in results)
    out = console().print
    out(f"{task_name}: {n} agents, {wins} succeeded ({100.0 * wins / n:.1f} %)", highlight=False)
    out(
        f"primitives per run: min {min(steps)}, median {statistics.median(steps):g}, "
        f"max {max(steps)}, mean {statistics.fmean(steps):.1f}, sd {statistics.pstdev(steps):.1f}",
        highlight=False,
    )
    aps: dict[str, list[int]] = {}
    for r in results:
        for ap in r.counts:
            aps.setdefault(ap, [])
    for ap, counts in aps.items():
        counts.extend(r.counts.get(ap, 0) for r in results)
        out(
            f"  {ap}: mean {statistics.fmean(counts):.1f}, sd {statistics.pstdev(counts):.1f}, "
            f"min {min(counts)}, max {max(counts)}",
            highlight=False,
        )
    ticks = sum(steps)
    rate = ticks / elapsed if elapsed > 0 else float("inf")
    out(f"{ticks} agent-ticks in {elapsed:.2f} s: {rate:,.0f} agent-ticks/s", highlight=False)
