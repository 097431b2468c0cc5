"""What learning writes into the task file: a policy table, or DBM nodes with provenance.

Learned DBMs are identified by their PF (state) within their SBM: a second run updates the
learned node of a state in place (its ap, next and reliability) and never adds a second one;
a hand-written DBM for the same PF is left alone and learned parents link to it. New DBMs go in
front of the SBM's list: they all name ``next`` explicitly, so no hand-written DBM's implicit
child (the item after it) changes.
"""

from __future__ import annotations

from ethobt.dsl.spec import Task
from ethobt.dsl.yamlio.edit import Edit
from ethobt.learning.insert import LearnedNode
from ethobt.learning.ltm import GOAL
from ethobt.learning.states import pf_for_state


def learned_policy(encoder: str, table: dict[str, str]) -> dict[str, object]:
    """A ``policy`` AP body; states no trial visited take the nearest learned state's action."""
    return {"policy": {"state": encoder, "unseen": "nearest", "table": dict(table)}}


def policy_edit(ap: str, encoder: str, table: dict[str, str]) -> Edit:
    """``action_patterns.<ap>`` becomes the learned ``{policy: {state, unseen, table}}``."""
    return Edit(("action_patterns", ap), learned_policy(encoder, table))


def dbm_edits(
    task: Task, sbm: str, nodes: list[LearnedNode], *, episodes: int, method: str
) -> list[Edit]:
    """Edits that put the Fig. 8 in-tree ``nodes`` (goal leaf first) into ``sbms.<sbm>.dbms``."""
    spec = task.sbms[sbm]
    by_pf = {d.pf: (j, d) for j, d in enumerate(spec.dbms)}
    taken = {d.name for d in spec.dbms}
    new_pfs: dict[str, str] = {}
    names: dict[str, str] = {}
    rows: list[tuple[int | None, dict[str, object]]] = []
    for node in nodes:
        pf, expression = pf_for_state(task, node.state)
        if expression is not None:
            new_pfs[pf] = expression
        existing = by_pf.get(pf)
        if existing is not None and existing[1].learned is None:
            names[node.state] = existing[1].name  # the user's own DBM for this state
            continue
        if existing is not None:
            name = existing[1].name
        else:
            name = node.action if node.action not in taken else f"{node.action}_when_{pf}"
            taken.add(name)
        names[node.state] = name
        learned = {"reliability": round(node.reliability, 3), "episodes": episodes}
        row: dict[str, object] = {
            "name": name,
            "pf": pf,
            "ap": node.action,
            "next": None if node.next_state == GOAL else names[node.next_state],
            "learned": {**learned, "method": method},
        }
        rows.append((None if existing is None else existing[0], row))
    edits = [Edit(("perception", name), expr) for name, expr in new_pfs.items()]
    base = ("sbms", sbm, "dbms")
    edits += [Edit((*base, j), row, flow=True) for j, row in rows if j is not None]
    fresh = [row for j, row in rows if j is None][::-1]  # root first, goal leaf last
    if fresh and spec.dbms:
        edits.append(Edit(base, fresh, before=True))
    elif fresh:
        edits.append(Edit(base, fresh))
    return edits
