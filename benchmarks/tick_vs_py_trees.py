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
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import py_trees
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
from ethobt import Interpreter, load_task  # noqa: E402
from ethobt.world import Percepts  # noqa: E402

Status = py_trees.common.Status


# ---------------------------------------------------------------------------- py_trees side


class Blackboard:
    """What the py_trees leaves share: this tick's percepts, the chosen action, a visit count."""

    def __init__(self) -> None:
        self.percepts: Percepts = {}
        self.selected: str | None = None
        self.visits = 0


class Condition(py_trees.behaviour.Behaviour):  # type: ignore[misc]
    """PF_i as a py_trees condition: SUCCESS when ``x_k > threshold``."""

    def __init__(self, name: str, key: str, board: Blackboard):
        super().__init__(name)
        self.key = key
        self.board = board

    def update(self) -> Status:
        self.board.visits += 1
        return Status.SUCCESS if self.board.percepts[self.key] > THRESHOLD else Status.FAILURE


class Action(py_trees.behaviour.Behaviour):  # type: ignore[misc]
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
                children=[Condition(f"pf{base + i}", f"x{base + i}", board), Action(f"ap{base + i}", board)],
            )
            for i in task.priority(j)
        ]
        sbms.append(py_trees.composites.Selector(f"s{j}", memory=False, children=seqs))
    root = py_trees.composites.Selector("sbms", memory=False, children=sbms)
    root.setup_with_descendants()
    return root


# ---------------------------------------------------------------------------- ethobt side


def ethobt_tick(interp: Interpreter) -> Callable[[Percepts], str | None]:
    """One interpreter tick: eqs. (1)-(5) and selection, then one step of the winning AP."""
    sbms, patterns = interp.sbms, interp.patterns

    def tick(percepts: Percepts) -> str | None:
        ev = interp.evaluate(percepts)
        if ev.dbm is None:
            return None
        ap = sbms[ev.sbm].dbm_aps[ev.dbm]
        patterns[ap].step(percepts)
        return ap

    return tick


def pytrees_tick(root: py_trees.behaviour.Behaviour, board: Blackboard) -> Callable[[Percepts], str | None]:
    def tick(percepts: Percepts) -> str | None:
        board.percepts = percepts
        board.selected = None
        root.tick_once()
        return board.selected

    return tick


# ---------------------------------------------------------------------------- timing


def per_tick(tick: Callable[[Percepts], Any], stream: Sequence[Percepts], budget: float) -> float:
    """Seconds per tick: best of 3 rounds, each cycling the stream for about ``budget`` s."""
    for p in stream[:3]:
        tick(p)
    best = float("inf")
    for _ in range(3):
        n = 0
        start = time.perf_counter()
        while True:
            for p in stream:
                tick(p)
            n += len(stream)
            elapsed = time.perf_counter() - start
            if elapsed >= budget:
                break
        best = min(best, elapsed / n)
    return best


def agreement(a: Callable[[Percepts], Any], b: Callable[[Percepts], Any], stream: Sequence[Percepts]) -> float:
    return sum(a(p) == b(p) for p in stream) / len(stream)


@dataclass
class Row:
    kind: Kind
    n_sbms: int
    n_dbms: int
    load_s: float
    ethobt_s: float
    pytrees_s: float
    visited: float
    random_agree: float


def measure(kind: Kind, n_sbms: int, n_dbms: int, directory: Path, ticks: int, budget: float) -> Row:
    syn = generate(n_sbms, n_dbms, kind, seed=n_sbms + n_dbms)
    path = syn.write(directory)
    start = time.perf_counter()
    interp = Interpreter(load_task(path).task)
    load_s = time.perf_counter() - start
    board = Blackboard()
    ours, theirs = ethobt_tick(interp), pytrees_tick(build_py_trees(syn, board), board)
    stream = coinciding_stream(syn, ticks, seed=1)
    for t, p in enumerate(stream):
        a, b = ours(p), theirs(p)
        if a != b:
            raise SystemExit(f"{syn.name}: tick {t}: ethobt selects {a}, py_trees {b}")
    board.visits = 0
    for p in stream:
        theirs(p)
    visited = board.visits / len(stream)
    random_agree = agreement(ours, theirs, random_stream(syn, min(ticks, 200), seed=2))
    ethobt_s = per_tick(ours, stream, budget)
    pytrees_s = per_tick(theirs, stream, budget)
    return Row(kind, n_sbms, n_dbms, load_s, ethobt_s, pytrees_s, visited, random_agree)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=100, help="distinct percept sets per stream")
    parser.add_argument("--budget", type=float, default=0.2, help="seconds per timing round")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("chain", "tree"):
            for n_sbms, n_dbms in SIZES:
                rows.append(measure(kind, n_sbms, n_dbms, Path(tmp), args.ticks, args.budget))
                r = rows[-1]
                print(r, flush=True)


if __name__ == "__main__":
    main()
