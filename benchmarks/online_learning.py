"""Learning while the task runs (issue 22 item 4): how often `run --learn` writes a tree that
works, and after how many primitives.

    python benchmarks/online_learning.py [--first-seed 0] [--seeds 20] [--budget 3000]
        [--task tasks/pbig_charging_learn.yaml] [--sbm pbig] [--json FILE] [--quick]

For every seed S: a fresh copy of the task, then what ``ethobt run COPY --learn SBM --seed S
--max-steps BUDGET`` runs (:func:`ethobt.learning.online.learn_online`, the world seed and the
learner's seed both S). Afterwards the file as written is checked as ``ethobt learn``'s
stopping rule checks: the SBM alone, greedily, from every start of the world with
``learning.check_seeds`` check seeds, each run must reach the SBM's goal. Printed per seed: the
instances, the writes (at which primitive of the run), and the check; then how many seeds
wrote a tree that passes, and the primitives until that write (median, quartiles, range).
Beside it, the peer: ``ethobt learn --sbm SBM --seed S`` offline on another copy, and the
primitives its episodes took to its stopping rule (its checks' primitives not counted).
``--quick``: seeds 0-1 and a budget of 1,500 (a smoke test).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from rich.console import Console  # noqa: E402
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn  # noqa: E402
from rich.table import Table  # noqa: E402

import ethobt  # noqa: E402
from ethobt.base.fileio import write_atomic  # noqa: E402
from ethobt.dsl.loading import LoadedTask, load_task  # noqa: E402
from ethobt.dsl.world import World  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.settings import RunSettings  # noqa: E402
from ethobt.learning import learn_sbm  # noqa: E402
from ethobt.learning.online import learn_online  # noqa: E402
from ethobt.learning.runner import alone  # noqa: E402
from ethobt.learning.verify import check_seeds, verify, world_starts  # noqa: E402


def _world(loaded: LoadedTask, seed: int) -> World:
    settings = RunSettings.resolve(loaded.task, seed=seed, validated=loaded.world_params)
    return ethobt.make_world(loaded.task, settings)


def _copy(source: Path, folder: Path) -> Path:
    path = folder / source.name
    write_atomic(path, source.read_bytes())
    return path


def one_seed(source: Path, sbm: str, seed: int, budget: int) -> dict[str, Any]:
    """``run --learn`` on a fresh copy, the check of what it wrote, and the offline peer."""
    with tempfile.TemporaryDirectory() as folder:
        path = _copy(source, Path(folder))
        loaded = load_task(path)
        world = _world(loaded, seed)
        clock = time.process_time()
        try:
            run = learn_online(loaded, world, sbm=sbm, budget=budget, seed=seed)
        finally:
            world.close()
        cpu = time.process_time() - clock
        written = load_task(path)
        check = None
        if run.writes:
            goal = written.task.sbms[sbm].goal
            assert goal is not None
            greedy = Interpreter(alone(written.task, sbm), path.parent)
            checking = _world(written, seed)
            seeds = check_seeds(written.task.learning.check_seeds)
            limit = written.task.learning.max_steps
            starts = world_starts(written.task)
            check = verify(greedy, checking, starts, seeds, max_steps=limit, until=[goal])
            checking.close()
        peer = _offline(source, sbm, seed)
    return {
        "seed": seed,
        "budget": budget,
        "instances": len(run.instances),
        "goals": sum(i.success for i in run.instances),
        "writes": [w.total for w in run.writes],
        "confirm": run.confirm,
        "check": None if check is None else str(check),
        "every_start": check is not None and check.complete,
        "primitives_to_working_write": run.writes[-1].total
        if check is not None and check.complete
        else None,
        "cpu_s": round(cpu, 3),
        **peer,
    }


def _offline(source: Path, sbm: str, seed: int) -> dict[str, Any]:
    """The peer: ``ethobt learn --sbm SBM --seed S`` to its stopping rule, on another copy."""
    with tempfile.TemporaryDirectory() as folder:
        loaded = load_task(_copy(source, Path(folder)))
        world = _world(loaded, seed)
        try:
            result = learn_sbm(loaded, world, sbm, seed=seed)
        finally:
            world.close()
    return {
        "offline_verified": result.verified,
        "offline_primitives": sum(e.primitives for e in result.episodes),
    }


def _spread(values: list[int]) -> str:
    if not values:
        return "-"
    if len(values) < 2:
        return f"{values[0]}"
    q1, median, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return f"median {median:.0f}, quartiles {q1:.0f}-{q3:.0f}, range {min(values)}-{max(values)}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=int, default=3000, help="primitives of each run")
    parser.add_argument("--task", type=Path, default=ROOT / "tasks" / "pbig_charging_learn.yaml")
    parser.add_argument("--sbm", default="pbig")
    parser.add_argument("--json", type=Path, help="one record per seed")
    parser.add_argument("--quick", action="store_true", help="seeds 0-1, budget 1,500")
    args = parser.parse_args()
    if args.quick:
        args.first_seed, args.seeds, args.budget = 0, 2, 1500
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    console = Console(width=120)
    rows = []
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        job = bar.add_task("seeds", total=len(seeds))
        for seed in seeds:
            bar.update(job, description=f"seed {seed}")
            rows.append(one_seed(args.task, args.sbm, seed, args.budget))
            bar.advance(job)
    table = Table(title=f"run {args.task.name} --learn {args.sbm} --max-steps {args.budget}")
    for column in ("seed", "instances", "goals", "writes at primitive", "check", "offline"):
        table.add_column(column)
    for r in rows:
        offline = f"{r['offline_primitives']}{'' if r['offline_verified'] else ' (rule not met)'}"
        writes = ", ".join(map(str, r["writes"])) or "-"
        table.add_row(
            str(r["seed"]), str(r["instances"]), str(r["goals"]), writes, r["check"] or "-",
            offline,
        )  # fmt: skip
    console.print(table)
    good = [r["primitives_to_working_write"] for r in rows if r["every_start"]]
    wrote = sum(bool(r["writes"]) for r in rows)
    peer = [r["offline_primitives"] for r in rows if r["offline_verified"]]
    print(f"seeds {seeds.start}-{seeds.stop - 1}, budget {args.budget} primitives each:")
    print(f"  wrote a tree: {wrote}/{len(rows)}")
    print(f"  wrote a tree that reaches the goal from every start: {len(good)}/{len(rows)}")
    print(f"  primitives until that write: {_spread(good)}")
    print(f"  peer, offline learn to its stopping rule ({len(peer)}/{len(rows)}): {_spread(peer)}")
    print(f"  CPU of the online runs: {sum(r['cpu_s'] for r in rows):.1f} s")
    if args.json is not None:
        write_atomic(args.json, "".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
