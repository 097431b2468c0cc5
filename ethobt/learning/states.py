"""Learning states: an encoder's bins for action patterns, PF patterns for DBM sequences.

For DBM-sequence learning (Sec. 5.5 of the ASM paper) a state is the set of the SBM's
candidate PFs that are active, written ``a+b`` (``(none)`` when none is). The PF of a DBM
learned for such a state is the one active PF itself, or a new PF named ``a_and_b`` whose
expression is the parts' expressions joined with ``and`` (``and`` is min, so it is active
exactly when all parts are).
"""

from __future__ import annotations

from collections.abc import Sequence

from ethobt.base.errors import InvalidInput
from ethobt.dsl.spec import Task, dbm_children
from ethobt.dsl.world import Percepts
from ethobt.engine.interpreter import Interpreter

NO_PF = "(none)"


class PatternStates:
    """The state of DBM-sequence learning: which candidate PFs are active."""

    def __init__(self, interp: Interpreter, pfs: Sequence[str]) -> None:
        self.names = tuple(pfs)
        self._signals = [interp.signals[interp.signal_index[n]] for n in pfs]

    def encode(self, percepts: Percepts) -> str:
        active = [n for n, pf in zip(self.names, self._signals, strict=True) if pf(percepts) > 0]
        return "+".join(active) or NO_PF


def state_pfs(state: str) -> list[str]:
    """The PF names of a pattern state (empty for ``(none)``)."""
    return [] if state == NO_PF else state.split("+")


def pf_for_state(task: Task, state: str) -> tuple[str, str | None]:
    """(PF name, expression to add or None if the PF exists) for a pattern state."""
    names = state_pfs(state)
    if len(names) == 1:
        return names[0], None
    name = "_and_".join(names)
    if name in task.perception:
        return name, None
    return name, " and ".join(f"({task.perception[n]})" for n in names)


def subgoal(task: Task, sbm: str, dbm: str) -> list[str]:
    """The PFs whose activity ends an AP-learning episode with success.

    An AP's subgoal is reached when the PF of any DBM downstream of the AP's DBM becomes
    active (move-to-box is done once turn or push would take over), or the SBM's goal.
    """
    spec = task.sbms[sbm]
    names = [d.name for d in spec.dbms]
    if dbm not in names:
        raise InvalidInput(f"SBM '{sbm}' has no DBM '{dbm}' (known: {', '.join(names)})")
    children = dbm_children(spec)
    out = []
    node = children[names.index(dbm)]
    while node is not None:
        out.append(spec.dbms[node].pf)
        node = children[node]
    if spec.goal is not None:
        out.append(spec.goal)
    return out
