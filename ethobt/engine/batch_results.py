"""The :class:`RunResult`\\ s of a batch run (:mod:`ethobt.engine.batch_run`), made when read.

A batch run ends with every agent's outcome, steps and one code per tick in arrays. Each
agent's :class:`RunResult` is many Python objects (a timeline of :class:`Segment`\\ s, the
counts, the final percepts): for 10,000 pbig_charging agents, making them cost about a
seventh of the run (docs/performance.md). A swarm ticked at 100 Hz reads how its episodes
went from ``steps`` and ``success``, which are arrays here; the results themselves are made
all at once, in one pass, the first time any is read, and are then the very ones the single
loop gives for each agent (tests/test_batch.py).
"""

from __future__ import annotations

import gc
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import overload

import numpy as np

from ethobt.engine.observers import TIMELINE_LIMIT, Mode, RunResult, Segment

#: what one tick's code stands for: (SBM, DBM, AP, mode, counts key)
Named = tuple[str, str | None, str | None, Mode, str]
#: (success, reason, message, terminated) of an episode by (how it ended, its SBM)
Ending = tuple[bool, str, str, bool]


@dataclass(frozen=True)
class Episodes:
    """How each agent's episode went, as a batch run leaves it (agent k in column k)."""

    outcome: np.ndarray  # how it ended (an index into the world's terminals, or a negative code)
    ended_sbm: np.ndarray  # the SBM it ended in
    steps: np.ndarray  # primitives executed
    codes: np.ndarray  # codes[tick, k]: what agent k's tick ran; read only within its steps
    finals: list[list[float | bool]]  # each agent's last percepts, in the layout's order


class BatchResults(Sequence[RunResult]):
    """Every agent's :class:`RunResult`, in agent order, made in one pass when first read.

    ``steps`` (primitives per agent) and ``success`` are arrays, read without making them.
    """

    def __init__(self, success: np.ndarray, steps: np.ndarray, make: Callable[[], list[RunResult]]):
        self.success = success
        self.steps = steps
        self._make: Callable[[], list[RunResult]] | None = make
        self._made: list[RunResult] = []

    def _all(self) -> list[RunResult]:
        if self._make is not None:
            self._made, self._make = self._make(), None  # the episode arrays go with the maker
        return self._made

    def __len__(self) -> int:
        return len(self.steps)

    @overload
    def __getitem__(self, index: int) -> RunResult: ...
    @overload
    def __getitem__(self, index: slice) -> list[RunResult]: ...
    def __getitem__(self, index: int | slice) -> RunResult | list[RunResult]:
        return self._all()[index]

    def __iter__(self) -> Iterator[RunResult]:
        return iter(self._all())


def make_results(
    episodes: Episodes,
    layout: Sequence[str],
    ending: Callable[[int, int], Ending],
    named: Callable[[np.ndarray], Mapping[int, Named]],
) -> list[RunResult]:
    """Every agent's :class:`RunResult` from its episode: ``ending(how, sbm)`` words its end
    as the single loop does, ``named(codes)`` says what each code stands for, and each
    stretch of one code is a segment (so each one after the first is a switch). The cyclic
    collector waits meanwhile: the results hold no cycles, and its passes over the many new
    containers took about half of this pass's time."""
    steps, codes = episodes.steps, episodes.codes
    ran = int(steps.max(initial=0))  # ticks beyond every agent's steps are never read
    codes = codes[: ran + 1]
    # where agent k's code changes within its steps, agent-major, as the loop below reads
    changed_at = (codes[1:] != codes[:-1]) & (np.arange(1, ran + 1)[:, None] < steps)
    ks, ts = np.nonzero(changed_at.T)
    bounds = np.searchsorted(ks, np.arange(len(steps) + 1)).tolist()
    changes = (ts + 1).tolist()
    first, changed = codes[0], codes[ts + 1, ks]
    segments = named(np.concatenate([first[steps > 0], changed]))
    first, changed = first.tolist(), changed.tolist()
    finals = episodes.finals
    heads: dict[tuple[int, int], Ending] = {}
    results = []
    with _collector_paused():
        for k, (how, sbm, n) in enumerate(
            zip(episodes.outcome.tolist(), episodes.ended_sbm.tolist(), steps.tolist(), strict=True)
        ):
            head = heads.get((how, sbm))
            if head is None:
                head = heads[how, sbm] = ending(how, sbm)
            timeline: deque[Segment] = deque(maxlen=TIMELINE_LIMIT)
            counts: dict[str, int] = {}
            lo = hi = bounds[k]
            if n:
                hi = bounds[k + 1]
                cuts = changes[lo:hi]
                cuts.append(n)
                a = 0
                for code, b in zip([first[k], *changed[lo:hi]], cuts, strict=True):
                    sbm_name, dbm_name, ap_name, mode, key = segments[code]
                    counts[key] = counts.get(key, 0) + b - a
                    timeline.append(Segment(a, b, sbm_name, dbm_name, ap_name, mode))
                    a = b
            final = dict(zip(layout, finals[k], strict=True))
            results.append(RunResult(*head[:2], n, *head[2:], timeline, counts, hi - lo, final))
    return results


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off for the block, then as it was."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
