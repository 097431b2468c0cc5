"""Action patterns stepped for a batch of agents, each agent with its own pattern state.

``repeat`` keeps one position per agent and ``rules`` is stateless, so both step every agent
in numpy (their conditions through :class:`~ethobt.engine.batch_expr.BatchExpression`);
every other kind (``policy``, ``rnnpb``, plug-ins) gets one instance per agent, built as the
single interpreter builds its own, and steps agent by agent. Either way an agent's step is
the single interpreter's ``_step``: reset first when the pattern takes over from another.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ethobt.dsl.registry import ActionPattern
from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch_expr import BatchExpression
from ethobt.engine.interpreter import RunStopped
from ethobt.engine.kinds.repeat import RepeatAP
from ethobt.engine.kinds.rules import RulesAP

#: ``(agents, resets, columns, rows) -> primitive index per agent (-1: no action)``
Stepper = Callable[[np.ndarray, np.ndarray, np.ndarray, Callable[[int], PerceptVector]], np.ndarray]


class BatchPatterns:
    """Every action pattern of a task for N agents; primitives are indices into ``primitives``."""

    def __init__(
        self,
        patterns: Mapping[str, ActionPattern],
        rebuild: Callable[[], Mapping[str, ActionPattern]],
        layout: PerceptLayout,
        primitives: Sequence[str],
        n: int,
    ):
        self.names = tuple(patterns)
        self.reduces = [dict(patterns[name].reduces) for name in self.names]
        index = {p: i for i, p in enumerate(primitives)}
        self._steppers: list[Stepper] = []
        own: list[dict[str, ActionPattern]] = []  # per-agent instances, built on first use

        def instances(k: int) -> dict[str, ActionPattern]:
            while len(own) <= k:
                own.append(dict(rebuild()))
            return own[k]

        for name in self.names:
            ap = patterns[name]
            if type(ap) is RepeatAP:
                self._steppers.append(_repeat(ap, index, n))
            elif type(ap) is RulesAP:
                self._steppers.append(_rules(ap, index, layout))
            else:
                self._steppers.append(_each(name, instances, index))

    def step(
        self,
        ap: int,
        agents: np.ndarray,
        resets: np.ndarray,
        columns: np.ndarray,
        rows: Callable[[int], PerceptVector],
    ) -> np.ndarray:
        """One step of pattern ``ap`` for ``agents`` (indices), resetting it first for those
        where ``resets`` holds; the primitive index per agent, -1 where it gives none."""
        return self._steppers[ap](agents, resets, columns, rows)


def step_patterns(
    patterns: BatchPatterns,
    ap: np.ndarray,
    mask: np.ndarray,
    active: np.ndarray,
    columns: np.ndarray,
    rows: Callable[[int], PerceptVector],
    prim: np.ndarray,
    ran: np.ndarray,
) -> None:
    """Step pattern ``ap[k]`` (-1: none) of every agent k in ``mask``, one call per pattern, as
    the single loop's ``_step`` does (reset first where ``active[k]``, the pattern that ran
    last, is another one); writes the primitive into ``prim`` and the pattern into ``ran``."""
    agents = np.flatnonzero(mask & (ap >= 0))
    if not agents.size:
        return
    order = np.argsort(ap[agents], kind="stable")  # the agents grouped by pattern
    agents = agents[order]
    which = ap[agents]
    cuts = [0, *(np.flatnonzero(np.diff(which)) + 1).tolist(), len(agents)]
    for start, end in zip(cuts[:-1], cuts[1:], strict=True):
        a, mine = int(which[start]), agents[start:end]
        prim[mine] = patterns.step(a, mine, active[mine] != a, columns, rows)
        ran[mine] = a


def _repeat(ap: RepeatAP, index: Mapping[str, int], n: int) -> Stepper:
    sequence = np.array([index[p] for p in ap.sequence], dtype=np.intp)
    position = np.zeros(n, dtype=np.intp)  # RepeatAP._next of each agent

    def step(
        agents: np.ndarray, resets: np.ndarray, columns: np.ndarray, rows: object
    ) -> np.ndarray:
        at = np.where(resets, 0, position[agents])
        position[agents] = (at + 1) % len(sequence)
        return sequence[at]

    return step


def _rules(ap: RulesAP, index: Mapping[str, int], layout: PerceptLayout) -> Stepper:
    rules = [
        (None if cond is None else BatchExpression(cond, layout), index[prim])
        for cond, prim in ap.rules
    ]

    def step(
        agents: np.ndarray,
        resets: np.ndarray,
        columns: np.ndarray,
        rows: Callable[[int], PerceptVector],
    ) -> np.ndarray:
        mine = columns[:, agents]
        out = np.full(len(agents), -1, dtype=np.intp)
        open_ = np.ones(len(agents), dtype=bool)
        for cond, prim in rules:  # the first rule that holds gives the primitive
            if cond is None:
                out[open_] = prim
                break
            holds = open_ & (cond(mine, lambda k: rows(int(agents[k]))) > 0.0)
            out[holds] = prim
            open_ &= ~holds
            if not open_.any():
                break
        return out

    return step


def _each(
    name: str, instances: Callable[[int], dict[str, ActionPattern]], index: Mapping[str, int]
) -> Stepper:
    def step(
        agents: np.ndarray,
        resets: np.ndarray,
        columns: np.ndarray,
        rows: Callable[[int], PerceptVector],
    ) -> np.ndarray:
        out = np.full(len(agents), -1, dtype=np.intp)
        for j, (k, reset) in enumerate(zip(agents.tolist(), resets.tolist(), strict=True)):
            ap = instances(k)[name]
            if reset:
                ap.reset()
            action = ap.step(rows(k))
            if action is not None:
                if not isinstance(action, str):
                    raise RunStopped(
                        f"action pattern '{name}' gives joint targets: a batch runs primitives"
                    )
                out[j] = index[action]
        return out

    return step
