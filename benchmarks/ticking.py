"""What the tick benchmarks share: the ethobt tick, interleaved timing rounds, target lines.

``tick_vs_py_trees.py`` and ``tick_vs_btcpp.py`` time ethobt against a peer on the
synthetic tasks of :mod:`benchmarks.synthetic`; both tick ethobt the way
:meth:`ethobt.Interpreter.run` does, and time both systems in interleaved rounds.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from rich.console import Console

from benchmarks.synthetic import SyntheticTask
from ethobt import Interpreter
from ethobt.dsl.world import PerceptLayout, Percepts, PerceptVector

Tick = Callable[[Any], Any]
#: A target line: (what, met or None if not measured, the measured numbers).
Target = tuple[str, bool | None, str]


def ethobt_tick(interp: Interpreter) -> Callable[[Percepts], str | None]:
    """One interpreter tick: eqs. (1)-(5) and selection, then one step of the AP that runs
    (the selected DBM's, else the SBM's ``explore`` AP), as in :meth:`Interpreter.run`."""
    sbms, patterns = interp.sbms, interp.patterns

    def tick(percepts: Percepts) -> str | None:
        ev = interp.evaluate(percepts)
        sbm = sbms[ev.sbm]
        ap = sbm.explore if ev.dbm is None else sbm.dbm_aps[ev.dbm]
        if ap is not None:
            patterns[ap].step(percepts)
        return ap

    return tick


def as_vectors(task: SyntheticTask, stream: Sequence[dict[str, float]]) -> list[PerceptVector]:
    """The stream as a world on the fast path hands it over: float64 vectors, x_k in slot k."""
    import numpy as np

    layout = PerceptLayout(f"x{k}" for k in range(task.n_dbms))
    return [PerceptVector(layout, np.array([p[n] for n in layout.names])) for p in stream]


def one_round(tick: Tick, stream: Sequence[Any], budget: float) -> float:
    """Seconds per tick over one round: the stream cycled in chunks for about ``budget`` s."""
    n, i, chunk = 0, 0, 10
    start = time.perf_counter()
    while True:
        for _ in range(chunk):
            tick(stream[i])
            i = (i + 1) % len(stream)
        n += chunk
        elapsed = time.perf_counter() - start
        if elapsed >= budget:
            return elapsed / n


def best_of_rounds(rounds: int, timers: Sequence[Callable[[], float]]) -> list[float]:
    """Best seconds per tick of each timer over ``rounds`` interleaved rounds (the machine is
    shared: a slow spell hits every system's round alike)."""
    best = [float("inf")] * len(timers)
    for _ in range(rounds):
        for k, timer in enumerate(timers):
            best[k] = min(best[k], timer())
    return best


def per_tick(
    ticks: Sequence[Tick], stream: Sequence[Any], budget: float, rounds: int = 5
) -> list[float]:
    """Best of ``rounds`` interleaved rounds for each tick function on the same stream."""
    return best_of_rounds(rounds, [lambda t=t: one_round(t, stream, budget) for t in ticks])


def print_targets(console: Console, targets: Sequence[Target]) -> None:
    """One ``MET`` / ``MISSED`` (or ``-``: not measured) line per target."""
    for what, met, numbers in targets:
        mark = {True: "[bold green]MET[/]", False: "[bold red]MISSED[/]", None: "[dim]-[/]"}[met]
        console.print(f"{mark} {what}: {numbers}", highlight=False)
