"""What can be known about a task and its world before a run (the second half of ``validate``).

:func:`check_references` checks the names a task uses against the task itself (every
name exists, each SBM's ``next`` links form an in-tree); :func:`check_world` checks the
task against its world backend's declaration in :mod:`ethobt.dsl.registry`:

- every percept an expression reads is one the world reports (a near match is suggested);
- no expression reads a perception filter, releaser or internal state: expressions read
  percepts only, so a filter that names another is refused with its expression to paste;
- an ``rnnpb`` model moves as many joints as the world has;
- a world that does not move by primitives (an arm: ``WorldKind.moves``) is sent none that
  would move it by the action patterns its SBMs run;
- ``world.params`` are the backend's keyword arguments, of the right types and ranges;
- ``world.start`` and every learning start are the backend's named starts.

So ``run`` on a file that passed ``validate`` fails only on what the world does at run time.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from pydantic import BaseModel, ValidationError

from ethobt.dsl import registry
from ethobt.dsl.registry import Loc, WorldKind
from ethobt.dsl.spec import SbmSpec, Task, dbm_children, expression_names, pattern_kind

#: ``need(name, table, what, loc)``: report ``name`` at ``loc`` unless ``table`` has it.
_Need = Callable[[str | None, Mapping[str, object], str, Loc], None]
#: One problem: where, what, and the character offset inside the scalar at ``loc``.
Problem = tuple[Loc, str, int]


def check_references(task: Task) -> list[tuple[Loc, str]]:
    """Every name used must exist; each SBM's ``next`` links must form an in-tree."""
    errors: list[tuple[Loc, str]] = []

    def need(name: str | None, table: Mapping[str, object], what: str, loc: Loc) -> None:
        if name is not None and name not in table:
            errors.append((loc, registry.unknown(what, name, table)))

    for name in set(task.perception) & set(task.releasers):
        errors.append((("releasers", name), f"'{name}' is both a perception filter and a releaser"))
    tables: dict[str, Mapping[str, object]] = {
        "primitive": task.primitives,
        "state encoder": task.state_encoders,
        "internal state": task.internal_states,
        "action pattern": task.action_patterns,
        "perception filter": task.perception,
    }
    for ap_name, ap in task.action_patterns.items():
        base: Loc = ("action_patterns", ap_name)
        for drive in ap.reduces:
            need(drive, task.internal_states, "internal state", (*base, "reduces", drive))
        for ref in pattern_kind(ap).references(ap):
            need(ref.name, tables[ref.what], ref.what, (*base, *ref.loc))
    signals = {**task.perception, **task.releasers}
    for sbm_name, sbm in task.sbms.items():
        base = ("sbms", sbm_name)
        for j, drive in enumerate(sbm.drives):
            need(drive, task.internal_states, "internal state", (*base, "drives", j))
        for j, pf in enumerate(sbm.perception):
            need(pf, task.perception, "perception filter", (*base, "perception", j))
        need(sbm.goal, task.perception, "perception filter", (*base, "goal"))
        need(sbm.explore, task.action_patterns, "action pattern", (*base, "explore"))
        if sbm.learn is not None:
            for j, pf in enumerate(sbm.learn.pfs):
                need(pf, task.perception, "perception filter", (*base, "learn", "pfs", j))
            for j, ap_name in enumerate(sbm.learn.aps):
                need(ap_name, task.action_patterns, "action pattern", (*base, "learn", "aps", j))
        errors.extend(_check_dbms(task, sbm, base, need, signals))
    return errors


def _check_dbms(
    task: Task, sbm: SbmSpec, base: Loc, need: _Need, signals: Mapping[str, object]
) -> list[tuple[Loc, str]]:
    errors: list[tuple[Loc, str]] = []
    names: dict[str, int] = {}
    for j, dbm in enumerate(sbm.dbms):
        loc: Loc = (*base, "dbms", j)
        if dbm.name in names:
            errors.append(((*loc, "name"), f"DBM name '{dbm.name}' is used twice in this SBM"))
        names.setdefault(dbm.name, j)
    for j, dbm in enumerate(sbm.dbms):
        loc = (*base, "dbms", j)
        need(dbm.pf, task.perception, "perception filter", (*loc, "pf"))
        need(dbm.releaser, signals, "releaser or perception filter", (*loc, "releaser"))
        need(dbm.ap, task.action_patterns, "action pattern", (*loc, "ap"))
        need(dbm.next, names, "DBM", (*loc, "next"))
    if errors:
        return errors
    ring = find_cycle(dbm_children(sbm))
    if ring:
        cycle = " -> ".join(sbm.dbms[i].name for i in (*ring, ring[0]))
        explicit = [i for i in ring if "next" in sbm.dbms[i].model_fields_set]
        errors.append(
            ((*base, "dbms", (explicit or ring)[0], "next"), f"'next' links form a cycle: {cycle}")
        )
    return errors


def find_cycle(children: list[int | None]) -> list[int] | None:
    """The nodes of one cycle of child links, in link order, or ``None``; O(nodes)."""
    state = [0] * len(children)  # 0 unvisited, 1 on the current walk, 2 reaches a leaf
    for start in range(len(children)):
        walk: list[int] = []
        node: int | None = start
        while node is not None and state[node] == 0:
            state[node] = 1
            walk.append(node)
            node = children[node]
        if node is not None and state[node] == 1:
            return walk[walk.index(node) :]
        for i in walk:
            state[i] = 2
    return None


def expressions(task: Task) -> Iterator[tuple[Loc, str | float | bool]]:
    """``(loc, source)`` of every expression in a task."""
    for table in ("perception", "releasers"):
        for name, source in getattr(task, table).items():
            yield (table, name), source
    for name, drive in task.internal_states.items():
        value = getattr(drive, "value", None)
        if value is not None:
            yield ("internal_states", name, "value"), value
    for name, features in task.state_encoders.items():
        for j, feature in enumerate(features):
            yield ("state_encoders", name, j, "value"), feature.value
    for name, ap in task.action_patterns.items():
        for loc, source in pattern_kind(ap).expressions(ap):
            yield ("action_patterns", name, *loc), source


def _offset(source: str, name: str) -> int:
    found = re.search(rf"(?<![\w.]){re.escape(name)}(?![\w])", source)
    return found.start() if found else 0


def _misread(task: Task, world: WorldKind, name: str) -> str:
    """Why an expression may not read ``name``, which ``world`` does not report."""
    signals = {**task.perception, **task.releasers}
    if name in signals:
        what = "perception filter" if name in task.perception else "releaser"
        return (
            f"'{name}' is a {what}; expressions read percepts, not other filters: "
            f"write out its expression ({signals[name]})"
        )
    if name in task.internal_states:
        return (
            f"'{name}' is an internal state; expressions read percepts only "
            "(list it under an SBM's 'drives')"
        )
    return registry.unknown("percept", name, world.percept_names(), f" for world '{world.name}'")


def check_percepts(task: Task, world: WorldKind) -> list[Problem]:
    """Every name an expression reads must be a percept of ``world``, not a task signal."""
    percepts = world.percept_names()
    problems: list[Problem] = []
    for loc, source in expressions(task):
        if isinstance(source, str):
            for name in sorted(expression_names(source) - percepts):
                problems.append((loc, _misread(task, world, name), _offset(source, name)))
    return problems


def _joint_mismatch(name: str, joints: int, world: WorldKind) -> str | None:
    """Why pattern ``name``, moving ``joints`` joints, cannot run on ``world`` (None: it can)."""
    if joints == world.joints:
        return None
    armed = [k.name for k in registry.worlds().values() if k.joints == joints]
    if world.joints == 0:
        hint = f" (worlds with {joints} joints: {', '.join(armed)})" if armed else ""
        return f"'{name}' moves {joints} joints; world '{world.name}' has none{hint}"
    hint = f"; use world {' or '.join(armed)}" if armed else ""
    return (
        f"'{name}' moves {joints} joints (its model's size); world '{world.name}' "
        f"has {world.joints}{hint}"
    )


def check_joints(task: Task, world: WorldKind, base_dir: Path) -> list[Problem]:
    """Each joint-moving action pattern must move as many joints as the world has."""
    problems: list[Problem] = []
    for name, ap in task.action_patterns.items():
        kind = pattern_kind(ap)
        loc: Loc = ("action_patterns", name, kind.name)
        try:
            joints = kind.joints(ap, base_dir)
        except (ValueError, RuntimeError) as err:  # a bad model file, or a kind not available
            problems.append((loc, str(err), 0))
            continue
        message = None if joints is None else _joint_mismatch(name, joints, world)
        if message is not None:
            problems.append((loc, message, 0))
    return problems


def _running(task: Task) -> dict[str, None]:
    """The action patterns a run can execute: those of the DBMs, explorers and learners."""
    names: dict[str, None] = {}
    for sbm in task.sbms.values():
        names.update(dict.fromkeys(dbm.ap for dbm in sbm.dbms))
        names.update(dict.fromkeys([sbm.explore] if sbm.explore else []))
        names.update(dict.fromkeys(sbm.learn.aps if sbm.learn else []))
    return names


def check_primitives(task: Task, world: WorldKind) -> list[Problem]:
    """On a world whose primitives only hold still, no action pattern it runs may send one
    that moves (it would silently not move)."""
    if world.moves:
        return []
    problems: list[Problem] = []
    for name in _running(task):
        ap = task.action_patterns.get(name)
        for ref in [] if ap is None else pattern_kind(ap).references(ap):
            p = task.primitives.get(ref.name) if ref.what == "primitive" else None
            if p is not None and (p.forward or p.turn):
                message = (
                    f"primitive '{ref.name}' moves (forward {p.forward:g} mm, turn {p.turn:g} "
                    f"deg); world '{world.name}' has no base: its primitives only hold still "
                    "(forward: 0, turn: 0)"
                )
                problems.append((("action_patterns", name, *ref.loc), message, 0))
    return problems


#: pydantic's range errors as the DSL words them: ``must be >= 0, got -0.1``
_RANGES = {
    "greater_than_equal": ">=",
    "greater_than": ">",
    "less_than_equal": "<=",
    "less_than": "<",
}
_BOUNDS = {">=": "ge", ">": "gt", "<=": "le", "<": "lt"}


def check_params(task: Task, world: WorldKind) -> tuple[BaseModel | None, list[Problem]]:
    """``world.params`` against the backend's declared keyword arguments (their one
    definition: names, types, defaults, ranges): the validated model, or the problems."""
    try:
        return world.params.model_validate(task.world.params), []
    except ValidationError as error:
        problems: list[Problem] = []
        allowed = world.params.model_fields
        for err in error.errors():
            key = str(err["loc"][0]) if err["loc"] else ""
            loc: Loc = ("world", "params", key) if key else ("world", "params")
            op = _RANGES.get(err["type"])
            if err["type"] == "extra_forbidden":
                where = f" for world '{world.name}'"
                problems.append((loc, registry.unknown("world parameter", key, allowed, where), 0))
            elif op is not None:
                bound = float((err.get("ctx") or {})[_BOUNDS[op]])
                message = f"world parameter '{key}' must be {op} {bound:g}, got {err['input']}"
                problems.append((loc, message, 0))
            else:
                problems.append((loc, f"world parameter '{key}': {err['msg']}", 0))
        return None, problems


def check_starts(task: Task, world: WorldKind) -> list[Problem]:
    """Named starts (``world.start``, each SBM's learning ``starts``) the backend knows."""
    if not world.starts:
        return []
    used: list[tuple[Loc, str]] = []
    if task.world.start is not None:
        used.append((("world", "start"), task.world.start))
    for sbm_name, sbm in task.sbms.items():
        for j, start in enumerate(sbm.learn.starts if sbm.learn else []):
            used.append((("sbms", sbm_name, "learn", "starts", j), start))
    where = f" for world '{world.name}'"
    unknown = [(loc, start) for loc, start in used if start not in world.starts]
    return [(loc, registry.unknown("start", s, world.starts, where), 0) for loc, s in unknown]


def check_world(
    task: Task, world: WorldKind, base_dir: Path
) -> tuple[BaseModel | None, list[Problem]]:
    """Everything :mod:`ethobt.dsl.checks` knows about ``task`` on ``world``, and the task's
    world parameters as the backend's validated model (None when there are problems): the
    one validation of a run's parameters."""
    params, problems = check_params(task, world)
    problems += [
        *check_starts(task, world),
        *check_percepts(task, world),
        *check_joints(task, world, base_dir),
        *check_primitives(task, world),
    ]
    return (params if not problems else None), problems
