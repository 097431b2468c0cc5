"""How far batching can speed the reproduction up: the per-agent share of a benchmark's time.

    python benchmarks/batch_bound.py [--bench asm_tables|learn_reliability] --first-seed 0 \
        --seeds 4 --backend inline --one-at-a-time --out /tmp/bound/asm.md --store /tmp/bound/store

Runs ``benchmarks/asm_tables.py`` (or ``--bench learn_reliability``) with the other arguments
(use ``--backend inline --one-at-a-time``: one process, the single loop) and times, exclusive
of what each calls,
the parts of its episodes. Issue 26 keeps each seed's learner state (Q tables, LTM graph)
per seed and batches only worlds and interpreters, so what stays per agent is the learner's
choice and update, its hooks (``PolicyTrial``, ``SequenceExplorer``: observers and
explorer), SPRL's LTM and shortest paths at an episode's end, a checked policy's table
lookup, and the job's code between episodes; the rest (the world, eqs. (1)-(5), the Fig. 11
and PF-pattern encodings, the task's own patterns, the tick loop) is what a batch can share.
However fast the batch, one-at-a-time / batched stays below 1 / (per-agent share)
(Amdahl), printed last. Wall-clock timers (``perf_counter``): run it on a quiet machine,
or read only the shares.
"""

from __future__ import annotations

import collections
import functools
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks import asm_tables, learn_reliability  # noqa: E402
from ethobt.engine import evaluation, interpreter, patterns  # noqa: E402
from ethobt.engine.kinds import policy, repeat, rules  # noqa: E402
from ethobt.learning import episodes, qlearning, sprl, states, tabular  # noqa: E402
from ethobt.sims import kinematic  # noqa: E402

SPENT: collections.Counter[str] = collections.Counter()
_STACK = [0.0]  # time of the calls inside the one running now


def timed(owner: Any, name: str, part: str) -> None:
    """Count ``owner.name``'s own time (less the timed calls it makes) under ``part``."""
    fn = getattr(owner, name)

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        _STACK.append(0.0)
        clock = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent = time.perf_counter() - clock
            SPENT[part] += spent - _STACK.pop()
            _STACK[-1] += spent

    setattr(owner, name, wrapper)


SHARED = {
    "the tick loop (Interpreter.run's own)": [(interpreter.Interpreter, "run")],
    "world": [(kinematic.KinematicWorld, "act"), (kinematic.KinematicWorld, "reset")],
    "eqs. (1)-(5)": [(evaluation.Evaluator, "evaluate")],
    "Fig. 11 and PF-pattern encodings": [
        (patterns.StateEncoder, "encode"), (states.PatternStates, "encode"),
    ],
    "the task's own patterns": [(rules.RulesAP, "step"), (repeat.RepeatAP, "step")],
}  # fmt: skip
PER_AGENT = {
    "learner's choice": [(tabular.Learner, "act")],
    "learner's update": [(sprl.Sprl, "step"), (qlearning.QLearning, "step"),
                         (qlearning.DynaQ, "step")],
    "SPRL's LTM and shortest paths": [(sprl.Sprl, "end_episode")],
    "hooks (PolicyTrial, SequenceExplorer)": [
        *((episodes.PolicyTrial, m) for m in ("step", "tick", "start", "end")),
        *((episodes.SequenceExplorer, m) for m in ("__call__", "tick", "start", "end")),
    ],
    "a checked policy's lookup": [(policy.PolicyAP, "step")],
}  # fmt: skip
JOBS = "the jobs' code between episodes (and the run's setup)"
BENCHES = {"asm_tables": asm_tables.main, "learn_reliability": learn_reliability.main}


def main() -> None:
    for part, methods in {**SHARED, **PER_AGENT}.items():
        for owner, name in methods:
            timed(owner, name, part)
    args = sys.argv[1:]
    bench = "asm_tables"
    if args[:1] == ["--bench"]:
        bench, args = args[1], args[2:]
    sys.argv = [f"{bench}.py", *args]
    clock = time.perf_counter()
    BENCHES[bench]()
    total = time.perf_counter() - clock
    SPENT[JOBS] = total - sum(SPENT.values())
    print(f"\n{bench}.py {' '.join(args)}: {total:.1f} s")
    for title, parts in (("can be batched", SHARED), ("per agent", {**PER_AGENT, JOBS: []})):
        share = sum(SPENT[p] for p in parts)
        print(f"{title}: {share:.1f} s = {100 * share / total:.1f} %")
        for p in parts:
            print(f"    {p:55s} {SPENT[p]:7.1f} s {100 * SPENT[p] / total:5.1f} %")
    agent = sum(SPENT[p] for p in (*PER_AGENT, JOBS))
    print(f"bound on one at a time / batched (1 / per-agent share): {total / agent:.2f}")


if __name__ == "__main__":
    main()
