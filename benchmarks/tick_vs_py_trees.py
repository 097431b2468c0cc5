"""Interpreter ticks per second against the conventional py_trees encoding (issue 6).

For every size of :mod:`benchmarks.synthetic` (1/10/100 SBMs x 4/40/400/4,000
DBMs, chains and in-trees) the script writes the task file, times
``ethobt.load_task`` + ``Interpreter`` construction, builds the py_trees tree
(per SBM a priority Selector over ``Sequence(condition PF_i, action AP_i)``
from the goal end back, under a top-level Selector over the SBMs), checks on a
seeded stream that both select the same action on every tick, then times both
on that stream and prints one table. Also: resident memory of a loaded
4,000-DBM task, and the cost of one ``tasks/pbig_charging.yaml`` tick.

Run: ``python benchmarks/tick_vs_py_trees.py`` (needs the ``[bench]`` extra).
"""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from rich import box
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.synthetic import (  # noqa: E402
    SIZES,
    THRESHOLD,
    Kind,
    SyntheticTask,
    coinciding_stream,
    generate,
    random_stream,
)
from benchmarks.ticking import ethobt_tick, per_tick, print_targets  # noqa: E402
from ethobt import Interpreter, load_task  # noqa: E402
from ethobt.dsl.world import Percepts  # noqa: E402
from ethobt.engine.observers import EachTick  # noqa: E402

Status = py_trees.common.Status


# ---------------------------------------------------------------------------- py_trees side


class Blackboard:
    """What the py_trees leaves share: this tick's percepts, the chosen action, a visit count."""

    def __init__(self) -> None:
        self.percepts: Percepts = {}
        self.selected: str | None = None
        self.visits = 0


class Condition(py_trees.behaviour.Behaviour):
    """PF_i as a py_trees condition: SUCCESS when ``x_k > threshold``."""

    def __init__(self, name: str, key: str, board: Blackboard):
        super().__init__(name)
        self.key = key
        self.board = board

    def update(self) -> Status:
        self.board.visits += 1
        return Status.SUCCESS if self.board.percepts[self.key] > THRESHOLD else Status.FAILURE


class Action(py_trees.behaviour.Behaviour):
    """AP_i as a py_trees action: records itself and keeps RUNNING, like a motor behaviour."""

    def __init__(self, name: str, board: Blackboard):
        super().__init__(name)
        self.board = board

    def update(self) -> Status:
        self.board.selected = self.name
        return Status.RUNNING


def build_py_trees(task: SyntheticTask, board: Blackboard) -> py_trees.behaviour.Behaviour:
    """Top-level Selector over the SBMs; per SBM a Selector of Sequence(PF_i, AP_i), goal first."""
    sbms = []
    for j in range(task.n_sbms):
        base = task.offset(j)
        seqs = [
            py_trees.composites.Sequence(
                f"d{base + i}",
                memory=False,
                children=[
                    Condition(f"pf{base + i}", f"x{base + i}", board),
                    Action(f"ap{base + i}", board),
                ],
            )
            for i in task.priority(j)
        ]
        sbms.append(py_trees.composites.Selector(f"s{j}", memory=False, children=seqs))
    root = py_trees.composites.Selector("sbms", memory=False, children=sbms)
    root.setup_with_descendants()
    return root


def pytrees_tick(
    root: py_trees.behaviour.Behaviour, board: Blackboard
) -> Callable[[Percepts], str | None]:
    def tick(percepts: Percepts) -> str | None:
        board.percepts = percepts
        board.selected = None
        root.tick_once()
        return board.selected

    return tick


@dataclass
class Row:
    kind: Kind
    n_sbms: int
    n_dbms: int
    load_s: float  # ethobt.load_task: YAML, pydantic model, reference checks
    compile_s: float  # Interpreter(task)
    ethobt_s: float
    pytrees_s: float
    tried: float  # mean Sequence(PF, AP) pairs py_trees ticks per tick
    random_agree: float

    @property
    def ratio(self) -> float:
        return self.pytrees_s / self.ethobt_s


def measure(kind: Kind, n_sbms: int, n_dbms: int, directory: Path, args: Any) -> Row:
    syn = generate(n_sbms, n_dbms, kind, seed=n_sbms + n_dbms)
    path = syn.write(directory)
    start = time.perf_counter()
    loaded = load_task(path)
    load_s = time.perf_counter() - start
    interp = Interpreter(loaded.task)
    compile_s = time.perf_counter() - start - load_s
    board = Blackboard()
    ours, theirs = ethobt_tick(interp), pytrees_tick(build_py_trees(syn, board), board)
    stream = coinciding_stream(syn, args.ticks, seed=1)
    for t, p in enumerate(stream):  # the check before timing: same action on every tick
        a, b = ours(p), theirs(p)
        if a != b:
            raise SystemExit(f"{syn.name}: tick {t}: ethobt selects {a}, py_trees {b}")
    timed = stream[: args.timing_sets]  # kept in cache, as percepts a world writes each tick
    board.visits = 0
    for p in timed:
        theirs(p)
    tried = board.visits / len(timed)
    randoms = random_stream(syn, 200, seed=2)
    random_agree = sum(ours(p) == theirs(p) for p in randoms) / len(randoms)
    ethobt_s, pytrees_s = per_tick([ours, theirs], timed, args.budget, args.rounds)
    return Row(kind, n_sbms, n_dbms, load_s, compile_s, ethobt_s, pytrees_s, tried, random_agree)


# ---------------------------------------------------------------------------- extra numbers


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def memory_of_loaded(directory: Path, kind: Kind, n: int) -> tuple[int, int, int]:
    """(tracemalloc bytes held, RSS growth, DBMs) of a loaded, compiled n-DBM task."""
    path = generate(1, n, kind, seed=n + 1).write(directory)
    gc.collect()
    rss = _rss_bytes()
    tracemalloc.start()
    loaded = load_task(path)
    held = (loaded, Interpreter(loaded.task))
    gc.collect()
    current, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    grown = _rss_bytes() - rss
    del held, loaded
    return current, grown, n


def pbig_charging_tick(budget: float, rounds: int) -> tuple[float, int]:
    """Seconds per interpreter tick of tasks/pbig_charging.yaml on recorded kinematic percepts."""
    from ethobt.sims.kinematic import KinematicWorld  # the world only records the percepts

    task = load_task(ROOT / "tasks" / "pbig_charging.yaml").task
    recorded: list[Percepts] = []
    Interpreter(task).run(
        KinematicWorld(primitives=task.primitive_table()),
        observers=[EachTick(lambda r: recorded.append(dict(r.percepts)))],
    )
    interp = Interpreter(task)
    (seconds,) = per_tick([ethobt_tick(interp)], recorded, budget, rounds)
    return seconds, len(recorded)


# ---------------------------------------------------------------------------- report


def table(rows: Sequence[Row], markdown: bool) -> Table:
    out = Table(
        title="ethobt interpreter vs py_trees: one tick (same seeded percepts, same selections)",
        box=box.MARKDOWN if markdown else box.SIMPLE_HEAVY,
    )
    heads = [
        "shape", "SBMs", "DBMs", "load+validate ms", "compile ms", "ethobt ticks/s",
        "py_trees ticks/s", "ratio", "ethobt µs/DBM", "py_trees µs/DBM tried", "DBMs tried",
        "x10 DBMs: time x", "agree (random)",
    ]  # fmt: skip
    for h in heads:
        out.add_column(h, justify="left" if h == "shape" else "right")
    by_key = {(r.kind, r.n_sbms, r.n_dbms): r for r in rows}
    for r in rows:
        smaller = by_key.get((r.kind, r.n_sbms, r.n_dbms // 10))
        growth = f"{r.ethobt_s / smaller.ethobt_s:.1f}" if smaller else "-"
        out.add_row(
            r.kind, str(r.n_sbms), f"{r.n_dbms:,}", f"{r.load_s * 1e3:,.0f}",
            f"{r.compile_s * 1e3:,.0f}", f"{1 / r.ethobt_s:,.0f}", f"{1 / r.pytrees_s:,.0f}",
            f"{r.ratio:.1f}", f"{r.ethobt_s * 1e6 / r.n_dbms:.3f}",
            f"{r.pytrees_s * 1e6 / r.tried:.2f}", f"{r.tried:,.0f}", growth,
            f"{r.random_agree:.0%}",
        )  # fmt: skip
    return out


def targets(rows: Sequence[Row], pbig_s: float) -> list[tuple[str, bool | None, str]]:
    """The issue's four targets: (what, met or None if not measured, the measured numbers)."""
    by_key = {(r.kind, r.n_sbms, r.n_dbms): r for r in rows}
    worst = min(rows, key=lambda r: r.ratio)
    growths = [
        (r.ethobt_s / by_key[(r.kind, r.n_sbms, 400)].ethobt_s, r)
        for r in rows
        if r.n_dbms == 4000 and (r.kind, r.n_sbms, 400) in by_key
    ]
    loads = [r for r in rows if r.n_dbms == 4000]
    out: list[tuple[str, bool | None, str]] = [
        (">= 3x py_trees ticks/s at every size", worst.ratio >= 3.0,
         f"lowest {worst.ratio:.1f}x ({worst.kind}, {worst.n_sbms} SBMs, {worst.n_dbms} DBMs)"),
    ]  # fmt: skip
    if growths:
        growth, g = max(growths, key=lambda x: x[0])
        text = f"largest x{growth:.1f} ({g.kind}, {g.n_sbms} SBMs)"
        out.append(("400 -> 4,000 DBMs: time per tick x <= 11", growth <= 11.0, text))
    else:
        out.append(("400 -> 4,000 DBMs: time per tick x <= 11", None, "not measured"))
    if loads:
        slow = max(loads, key=lambda r: r.load_s)
        text = (
            f"slowest {slow.load_s:.2f} s ({slow.kind}, {slow.n_sbms} SBMs); fastest "
            f"{min(r.load_s for r in loads):.2f} s"
        )
        out.append(("load + validate a 4,000-DBM task < 1 s", slow.load_s < 1.0, text))
    else:
        out.append(("load + validate a 4,000-DBM task < 1 s", None, "not measured"))
    out.append(("one tick of pbig_charging.yaml < 50 µs", pbig_s < 50e-6, f"{pbig_s * 1e6:.1f} µs"))
    return out


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--ticks", type=int, default=100, help="distinct percept sets per stream")
    parser.add_argument(
        "--timing-sets", type=int, default=8, help="percept sets cycled while timing"
    )
    parser.add_argument("--budget", type=float, default=0.1, help="seconds per timing round")
    parser.add_argument("--rounds", type=int, default=5, help="timing rounds (best is kept)")
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    parser.add_argument("--max-dbms", type=int, default=4000, help="skip larger sizes (quick run)")
    args = parser.parse_args(argv)
    console = Console(width=250)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        held, grown, n = memory_of_loaded(Path(tmp), "tree", min(4000, args.max_dbms))
        for kind in ("chain", "tree"):
            for n_sbms, n_dbms in SIZES:
                if n_dbms > args.max_dbms:
                    continue
                rows.append(measure(kind, n_sbms, n_dbms, Path(tmp), args))
                r = rows[-1]
                console.log(f"{r.kind} {r.n_sbms}x{r.n_dbms}: {r.ratio:.1f}x py_trees")
    pbig_s, recorded = pbig_charging_tick(args.budget, args.rounds)
    console.print(table(rows, args.markdown))
    console.print(
        f"Memory of a loaded {n:,}-DBM task (1 SBM, in-tree; LoadedTask + Interpreter): "
        f"{held / 2**20:.1f} MiB held (tracemalloc), RSS grew {grown / 2**20:.1f} MiB."
    )
    console.print(
        f"tasks/pbig_charging.yaml: {pbig_s * 1e6:.1f} µs per tick (evaluate + AP step, "
        f"{recorded} percept sets recorded from a kinematic run, world excluded)."
    )
    print_targets(console, targets(rows, pbig_s))
    console.print(
        f"python {sys.version.split()[0]}, py_trees {importlib.metadata.version('py_trees')}, "
        f"numpy {np.__version__}; selections checked on {args.ticks} percept sets, timed on a "
        f"cycle of {args.timing_sets}, best of {args.rounds} rounds of {args.budget} s"
    )


if __name__ == "__main__":
    main()
