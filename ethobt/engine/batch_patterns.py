"""Action patterns stepped for a batch of agents, each agent with its own pattern state.

``repeat`` keeps one position per agent and ``rules`` is stateless, so both step every agent
in numpy (their conditions through :class:`~ethobt.engine.batch_expr.BatchExpression`);
every other kind (``policy``, ``rnnpb``, plug-ins) gets one instance per agent, built as the
single interpreter builds its own, and steps agent by agent. Either way an agent's step is
the single interpreter's ``_step``: reset first when the pattern takes over from another.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ethobt.dsl.registry import ActionPattern
from ethobt.dsl.world import PerceptLayout, PerceptVector
from ethobt.engine.batch_expr import BatchExpression, Memo
from ethobt.engine.interpreter import RunStopped
from ethobt.engine.kinds.repeat import RepeatAP
from ethobt.engine.kinds.rules import RulesAP


@dataclass(frozen=True)
class Agents:
    """The agents that one pattern steps this tick: ``local`` indexes the tick's columns and
    ``rows``, ``ids`` are the agents' indices in the batch (their pattern state), ``resets``
    where the pattern takes over from another."""

    local: np.ndarray
    ids: np.ndarray
    resets: np.ndarray
    rows: Callable[[int], PerceptVector]


#: ``(agents, columns, out)``: writes each agent's primitive index into ``out`` (-1: none)
Stepper = Callable[[Agents, np.ndarray, np.ndarray], None]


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

    def step(self, ap: int, agents: Agents, columns: np.ndarray) -> np.ndarray:
        """One step of pattern ``ap`` for ``agents`` (resetting it first where they say so);
        the primitive index per agent, -1 where it gives none."""
        out = np.full(len(agents.local), -1, dtype=np.intp)
        self._steppers[ap](agents, columns, out)
        return out


def step_patterns(
    patterns: BatchPatterns,
    ap: np.ndarray,
    mask: np.ndarray,
    active: np.ndarray,
    columns: np.ndarray,
    rows: Callable[[int], PerceptVector],
    prim: np.ndarray,
    ran: np.ndarray,
    ids: np.ndarray | None = None,
) -> None:
    """Step pattern ``ap[k]`` (-1: none) of every agent k in ``mask``, one call per pattern, as
    the single loop's ``_step`` does (reset first where ``active[k]``, the pattern that ran
    last, is another one); writes the primitive into ``prim`` and the pattern into ``ran``.
    ``ids``: the agents' indices in the batch where the arrays hold only some (default: all)."""
    agents = np.flatnonzero(mask & (ap >= 0))
    if not agents.size:
        return
    order = np.argsort(ap[agents], kind="stable")  # the agents grouped by pattern
    agents = agents[order]
    which = ap[agents]
    cuts = [0, *(np.flatnonzero(np.diff(which)) + 1).tolist(), len(agents)]
    for start, end in zip(cuts[:-1], cuts[1:], strict=True):
        a, mine = int(which[start]), agents[start:end]
        group = Agents(mine, mine if ids is None else ids[mine], active[mine] != a, rows)
        prim[mine] = patterns.step(a, group, columns)
        ran[mine] = a


def _repeat(ap: RepeatAP, index: Mapping[str, int], n: int) -> Stepper:
    sequence = np.array([index[p] for p in ap.sequence], dtype=np.intp)
    position = np.zeros(n, dtype=np.intp)  # RepeatAP._next of each agent

    def step(agents: Agents, columns: np.ndarray, out: np.ndarray) -> None:
        at = np.where(agents.resets, 0, position[agents.ids])
        position[agents.ids] = (at + 1) % len(sequence)
        out[:] = sequence[at]

    return step


def _rules(ap: RulesAP, index: Mapping[str, int], layout: PerceptLayout) -> Stepper:
    rules = [
        (None if cond is None else BatchExpression(cond, layout), index[prim])
        for cond, prim in ap.rules
    ]
    names = {n for cond, _ in ap.rules if cond is not None for n in cond.names}
    read = {layout.index[n] for n in names if n in layout.index}  # not the constants
    #: the percept slots the conditions read: only those rows are gathered for a group
    slots = np.array(sorted(read), dtype=np.intp)[:, None]

    def step(agents: Agents, columns: np.ndarray, out: np.ndarray) -> None:
        local = agents.local
        if len(local) == columns.shape[1]:
            mine = columns
        else:  # the other rows stay unset: no condition reads them
            mine = np.empty((columns.shape[0], len(local)))
            mine[slots[:, 0]] = columns[slots, local]
        open_ = np.ones(len(local), dtype=bool)
        memo: Memo = {}  # the conditions' shared subexpressions, computed once
        for cond, prim in rules:  # the first rule that holds gives the primitive
            if cond is None:
                out[open_] = prim
                break
            holds = open_ & (cond(mine, lambda k: agents.rows(int(local[k])), memo) > 0.0)
            out[holds] = prim
            open_ &= ~holds
            if not open_.any():
                break

    return step


def _each(
    name: str, instances: Callable[[int], dict[str, ActionPattern]], index: Mapping[str, int]
) -> Stepper:
    def step(agents: Agents, columns: np.ndarray, out: np.ndarray) -> None:
        local, ids, resets = agents.local.tolist(), agents.ids.tolist(), agents.resets.tolist()
        for j, (k, agent, reset) in enumerate(zip(local, ids, resets, strict=True)):
            ap = instances(agent)[name]
            if reset:
                ap.reset()
            action = ap.step(agents.rows(k))
            if action is not None:
                if not isinstance(action, str):
                    raise RunStopped(
                        f"action pattern '{name}' gives joint targets: a batch runs primitives"
                    )
                out[j] = index[action]

    return step
