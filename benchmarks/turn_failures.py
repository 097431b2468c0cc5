"""Why learned turns fail: each greedy run after the paper's 10 trials, sorted by how it ended.

    python benchmarks/turn_failures.py [--first-seed 0] [--seeds 100] [--method sprl]

For every seed and Fig. 12 start, turn is learned as in Table 3 (``benchmarks/asm_tables.py
--protocol paper``), then runs greedily once in the otherwise hand-coded task. A run is
``empty`` (no table: no trial handed over at the subgoal on a successful episode), ``ok``, or
a failure: ``unseen`` (most turn ticks in states the table lacks), ``2-cycle`` (most state
changes return to the state before the last, the table's actions reversing across one bin
edge) or ``other`` (with the run's reason). docs/learning.md quotes its counts.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks import asm_tables, slices  # noqa: E402
from benchmarks.stats import rate_text  # noqa: E402
from ethobt.dsl.loading import LoadedTask, load_task  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.observers import EachTick, TickRecord  # noqa: E402
from ethobt.learning import learn_ap  # noqa: E402

AP = "turn"


def classify(loaded: LoadedTask, method: str, seed: int, start: str) -> str:
    _, rule, budget = asm_tables.PROTOCOLS["paper"]
    run = learn_ap(
        loaded, asm_tables.world(loaded, seed), AP, method=method, episodes=budget, seed=seed,
        start=start, protocol=rule,
    )  # fmt: skip
    if not run.edits:
        return "empty"
    policy = run.edits[0].value
    table = policy["policy"]["table"]
    encoder = Interpreter(loaded.task).encoders[policy["policy"]["state"]]
    states: list[str] = []

    def seen(record: TickRecord) -> None:
        if record.ap == AP:
            states.append(encoder.encode(record.percepts))

    evaluation = asm_tables.evaluation_seed(seed)
    result = asm_tables.run_with(loaded, {AP: policy}, evaluation, start, [EachTick(seen)])
    return "ok" if result.success else failure(states, table, result.reason)


def failure(states: Sequence[str], table: Mapping[str, str], reason: str) -> str:
    """How a failed run ended, from the turn's state at each of its ticks."""
    changes = [s for i, s in enumerate(states) if i == 0 or states[i - 1] != s]
    back = sum(changes[i] == changes[i - 2] for i in range(2, len(changes)))
    if sum(s not in table for s in states) > len(states) / 2:
        return "fail: unseen"
    if back > len(changes) / 2:
        return "fail: 2-cycle"
    return f"fail: other ({reason})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    slices.add_options(parser, 100)
    parser.add_argument("--method", default="sprl")
    args = parser.parse_args()
    loaded = load_task(asm_tables.LEARN_TASK)
    kinds = Counter(
        classify(loaded, args.method, seed, start)
        for seed in slices.seed_range(args)
        for start in asm_tables.STARTS
    )
    runs = sum(kinds.values())
    seeds = slices.seeds_text(slices.seed_range(args))
    print(f"{args.method}, {seeds} x {len(asm_tables.STARTS)} starts:")
    for kind, n in sorted(kinds.items()):
        print(f"  {kind:24s} {rate_text(n, runs)}")


if __name__ == "__main__":
    main()
