"""Learning in the physics world: `ethobt learn --world bullet` beside the kinematic world, and
each world's learned result run in the other (docs/learning-worlds.md).

    python benchmarks/learn_worlds.py [--first-seed 0] [--seeds 10] [--target ap:turn ...]
        [--learn-world kinematic|bullet ...] [--run-seeds 3] [--episodes N] [--start S]
        [--json FILE] [--quick] [--jobs 1] [--backend local|ray|inline]
        [--store results/learn_worlds]

For each learning world, target (the three APs of ``tasks/pbig_learn.yaml``, the two SBMs of
``tasks/pbig_charging_learn.yaml``) and seed, one ``ethobt.learn`` call as ``ethobt learn
TASK --ap|--sbm NAME --seed S --world W`` makes it: the task's settings (budget, check seeds),
the world of its ``world:`` block on backend W, written only if it helps. Its wall time, its
episodes and whether the stopping rule was met are recorded. Then what it learned (the text it
would write, written or not) is run in every run world from every start with ``--run-seeds``
world seeds the checks never used, as the stopping rule runs it: an AP inside the whole task
(its goal), an SBM alone up to its own goal. A seed counts as "every start" when all its runs
from all starts reach the goal.

``--quick`` is a smoke run for the tests: seed 0, move_to_box, 3 episodes, the left start,
learned in the kinematic world and run in both, in this process.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ethobt  # noqa: E402
from benchmarks import sharding, slices  # noqa: E402
from benchmarks.stats import rate_text  # noqa: E402
from ethobt.base.fileio import write_atomic  # noqa: E402
from ethobt.dsl.loading import load_task  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.learning.runner import alone  # noqa: E402
from ethobt.learning.verify import world_starts  # noqa: E402

TASKS = ROOT / "tasks"
TASK_FILES = ("pbig_learn.yaml", "pbig_charging_learn.yaml")
TARGETS = ("ap:move_to_box", "ap:push", "ap:turn", "sbm:pbig", "sbm:charging")
WORLDS = ("kinematic", "bullet")
RUN_SEED_BASE = 2_000_000  # world seeds of the runs: apart from episodes' and checks' seeds


def task_file(target: str) -> str:
    return TASK_FILES[0] if target.startswith("ap:") else TASK_FILES[1]


def run_everywhere(
    path: Path, target: str, worlds: Sequence[str], seeds: Sequence[int], start: str | None
) -> dict[str, dict[str, Any]]:
    """The learned file run greedily in each world, from every start (or ``start``), with
    every seed: an AP inside the whole task, an SBM alone up to its goal (the stopping rule's
    runs, on seeds apart from its own)."""
    kind, name = target.split(":")
    out = {}
    for backend in worlds:
        loaded = load_task(path, backend)
        task, until, limit = loaded.task, None, None
        if kind == "sbm":
            goal = task.sbms[name].goal
            task, until = alone(task, name), [goal] if goal else None
            limit = loaded.task.learning.max_steps
        starts = [start] if start else world_starts(loaded.task)
        interp = Interpreter(task, path.parent)
        world = ethobt.learning_world(loaded, backend)
        try:
            ok = {
                (st, s): interp.run(world, seed=s, start=st, max_steps=limit, until=until).success
                for st in starts
                for s in seeds
            }
        finally:
            world.close()
        out[backend] = {
            "runs": len(ok),
            "successes": sum(ok.values()),
            "every_start_seeds": sum(all(ok[st, s] for st in starts) for s in seeds),
            "by_start": {st: sum(ok[st, s] for s in seeds) for st in starts},
        }
    return out


def learn_job(job: tuple[str, str, int, int | None, str | None, int, tuple[str, ...]]) -> dict:
    """One ``ethobt learn --world W`` on a copy of the task file, then its result run in
    every run world."""
    learn_world, target, seed, episodes, start, run_seeds, run_worlds = job
    kind, name = target.split(":")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / task_file(target)
        shutil.copy(TASKS / path.name, path)
        options: dict[str, Any] = {} if episodes is None else {"episodes": episodes}
        clock = time.perf_counter()
        run = ethobt.learn(
            path, learn_world, seed=seed, start=start, **{kind: name}, **options
        )
        seconds = time.perf_counter() - clock
        learned = Path(folder) / "learned" / path.name
        learned.parent.mkdir()
        write_atomic(learned, run.new_text)
        seeds = [RUN_SEED_BASE + k for k in range(run_seeds)]
        runs = run_everywhere(learned, target, run_worlds, seeds, start) if run.edits else {}
    return {
        "learn_world": learn_world,
        "target": target,
        "seed": seed,
        "method": run.learner.method,
        "episodes": len(run.episodes),
        "successes": sum(e.success for e in run.episodes),
        "primitives": sum(e.steps for e in run.episodes),
        "verified": run.verified,
        "learned": bool(run.edits),
        "written": run.written,
        "seconds": seconds,
        "runs": runs,
        "run_seeds": run_seeds,
    }


def report(results: list[dict], run_worlds: Sequence[str], run_seeds: int) -> None:
    """One row per (target, learning world): wall time, stopping rule, and per run world the
    seeds whose runs reach the goal from every start (a seed with nothing learned counts as
    not reaching it) and the runs that do."""
    head = ["target", "learned in", "seeds", "wall s mean (min–max)", "rule met", "written"]
    head += [f"run in {w}: every start" for w in run_worlds]
    head += [f"run in {w}: runs" for w in run_worlds]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in results:
        groups.setdefault((r["target"], r["learn_world"]), []).append(r)
    for (target, world), rows in groups.items():
        n = len(rows)
        secs = [r["seconds"] for r in rows]
        cells = [
            target, world, f"{rows[0]['seed']}–{rows[-1]['seed']}",
            f"{statistics.fmean(secs):.1f} ({min(secs):.1f}–{max(secs):.1f})",
            f"{sum(r['verified'] for r in rows)}/{n}", f"{sum(r['written'] for r in rows)}/{n}",
        ]
        for w in run_worlds:
            every = sum(r["runs"][w]["every_start_seeds"] == run_seeds for r in rows if r["runs"])
            cells.append(f"{every}/{n}")
        for w in run_worlds:
            runs = [r["runs"][w] for r in rows if r["runs"]]
            cells.append(rate_text(sum(x["successes"] for x in runs), sum(x["runs"] for x in runs)))
        print("| " + " | ".join(cells) + " |")
    print("\nwall time of each learn call (s), by seed:")
    for (target, world), rows in groups.items():
        each = ", ".join(f"{r['seed']}: {r['seconds']:.1f}" for r in rows)
        print(f"  {target} in {world}: {each}")


def records(results: list[dict]) -> list[dict[str, Any]]:
    """One record per learn call and one per (learn call, run world)."""
    out = []
    for r in results:
        kind, name = r["target"].split(":")
        common = {kind: name, "seed": r["seed"], "learn_world": r["learn_world"]}
        out.append(slices.record(
            **common, method=r["method"], start="all", trials=r["episodes"],
            successes=r["successes"], primitives=r["primitives"], succeeded=r["verified"],
            learned=r["learned"], written=r["written"], seconds=r["seconds"],
        ))
        for world, runs in r["runs"].items():
            out.append(slices.record(
                **common, run_world=world, start="all", trials=0, successes=runs["successes"],
                runs=runs["runs"], succeeded=runs["every_start_seeds"] == r["run_seeds"],
                every_start_seeds=runs["every_start_seeds"], by_start=runs["by_start"],
            ))
    return out


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    slices.add_options(parser, 10)
    parser.add_argument("--target", action="append", choices=TARGETS, help="ap:NAME or sbm:NAME")
    parser.add_argument("--learn-world", action="append", choices=WORLDS, help="learn here")
    parser.add_argument("--run-world", action="append", choices=WORLDS, help="run here")
    parser.add_argument("--run-seeds", type=int, default=3, help="world seeds per start of runs")
    parser.add_argument("--episodes", type=int, default=None, help="budget (default: task's)")
    parser.add_argument("--start", default=None, help="learn and run from this start only")
    parser.add_argument("--quick", action="store_true", help="smoke run (seconds)")
    sharding.add_options(parser, "learn_worlds")
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds, args.target, args.learn_world = 1, ["ap:move_to_box"], ["kinematic"]
        args.episodes, args.start, args.run_seeds, args.backend = 3, "left", 1, "inline"
        args.store = Path(tempfile.mkdtemp(prefix="learn_worlds-"))
    seeds = slices.seed_range(args)
    targets = list(dict.fromkeys(args.target or TARGETS))  # in the order given
    learn_worlds = [w for w in WORLDS if w in (args.learn_world or WORLDS)]
    run_worlds = tuple(w for w in WORLDS if w in (args.run_world or WORLDS))
    jobs = [
        (w, t, s, args.episodes, args.start, args.run_seeds, run_worlds)
        for w in learn_worlds
        for s in seeds  # seed by seed: a run stopped early has every target for its seeds
        for t in targets
    ]
    files = sharding.digest(*(TASKS / name for name in TASK_FILES))  # whatever the slice
    clock = time.perf_counter()
    try:
        with sharding.Shards(args, files) as shards:
            results = shards.map("ethobt learn --world", "learn", learn_job, jobs)
    finally:
        if args.quick:
            shutil.rmtree(args.store, ignore_errors=True)
    slices.write_records(args.json, records(results))
    print(
        f"{slices.seeds_text(seeds)}; runs: {args.run_seeds} world seeds per start from "
        f"{args.start or 'every start'}; {time.perf_counter() - clock:.0f} s on the "
        f"{args.backend} backend\n"
    )
    report(results, run_worlds, args.run_seeds)


if __name__ == "__main__":
    main()
