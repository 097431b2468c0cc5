"""show-tree: the SBM/DBM structure as rich text, JSON, Graphviz DOT or Mermaid.

With an :class:`~ethobt.engine.values.Evaluation`, every SBM shows its eq. (5)
value and every DBM its V (eq. (1)) and V̂ (eq. (2)); the selection of eq. (4)
is marked.
"""

from __future__ import annotations

import json
from typing import NotRequired, TypedDict

from rich.tree import Tree

from ethobt.base.bounded import finite_json
from ethobt.dsl.spec import dbm_children
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.values import Evaluation

FORMATS = ("text", "json", "dot", "mermaid")


class DbmData(TypedDict):
    """One DBM: its PF, releaser, AP and child; with an evaluation, V and V̂ (eqs. (1)-(2))."""

    pf: str
    releaser: str
    ap: str
    next: str | None
    learned: NotRequired[dict[str, object]]
    value: NotRequired[float]
    passed: NotRequired[float]


class SbmData(TypedDict):
    """One SBM: its drives, perception, goal, explore AP and DBMs; with an evaluation, eq. (5)."""

    drives: list[str]
    perception: list[str]
    goal: str | None
    explore: str | None
    dbms: dict[str, DbmData]
    value: NotRequired[float]


class SelectedData(TypedDict):
    """The selection of eq. (4)."""

    sbm: str
    dbm: str | None
    ap: str | None


class TreeData(TypedDict):
    """``ethobt show-tree --format json``."""

    task: str
    sbms: dict[str, SbmData]
    selected: NotRequired[SelectedData]


def tree_data(interp: Interpreter, ev: Evaluation | None = None) -> TreeData:
    """The stable JSON contract of ``ethobt show-tree --format json``."""
    task = interp.task
    sbms: dict[str, SbmData] = {}
    for i, (name, sbm) in enumerate(task.sbms.items()):
        children = dbm_children(sbm)
        dbms: dict[str, DbmData] = {}
        for j, d in enumerate(sbm.dbms):
            child = children[j]
            entry: DbmData = {
                "pf": d.pf,
                "releaser": d.releaser_name,
                "ap": d.ap,
                "next": None if child is None else sbm.dbms[child].name,
            }
            if d.learned is not None:
                entry["learned"] = d.learned.model_dump(exclude_none=True)
            if ev is not None:
                entry["value"] = ev.dbm_values[i][j]
                entry["passed"] = ev.dbm_passed[i][j]
            dbms[d.name] = entry
        info: SbmData = {
            "drives": list(sbm.drives),
            "perception": list(sbm.perception),
            "goal": sbm.goal,
            "explore": sbm.explore,
            "dbms": dbms,
        }
        if ev is not None:
            info["value"] = ev.sbm_values[i]
        sbms[name] = info
    out: TreeData = {"task": task.name, "sbms": sbms}
    if ev is not None:
        chosen = interp.sbms[ev.sbm]
        out["selected"] = {
            "sbm": chosen.name,
            "dbm": None if ev.dbm is None else chosen.dbm_names[ev.dbm],
            "ap": None if ev.dbm is None else chosen.dbm_aps[ev.dbm],
        }
    return out


def render_json(interp: Interpreter, ev: Evaluation | None = None) -> str:
    """Always valid JSON: a value that is not finite is written as null."""
    return json.dumps(finite_json(tree_data(interp, ev)), indent=2, allow_nan=False)


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def render_text(interp: Interpreter, ev: Evaluation | None = None) -> Tree:
    """A rich tree: task -> SBMs -> DBMs, listed from the first behaviour to the goal."""
    data = tree_data(interp, ev)
    selected = data.get("selected")
    root = Tree(f"[bold]{data['task']}[/bold]")
    for name, sbm in data["sbms"].items():
        here = selected is not None and selected["sbm"] == name
        mark = " [green]◀ selected[/green]" if here else ""
        value = f"  V_SBM={_fmt(sbm['value'])}" if "value" in sbm else ""
        label = f"[bold cyan]SBM {name}[/bold cyan]{value}{mark}"
        node = root.add(label)
        node.add(f"drives: {', '.join(sbm['drives']) or '-'}   goal: {sbm['goal'] or '-'}")
        if sbm["explore"]:
            node.add(f"explore: {sbm['explore']}")
        for dname, d in sbm["dbms"].items():
            vals = f"  V={_fmt(d['value'])} V̂={_fmt(d['passed'])}" if "value" in d else ""
            chosen = here and selected is not None and selected["dbm"] == dname
            arrow = f" → {d['next']}" if d["next"] else " (goal leaf)"
            rel = "" if d["releaser"] == d["pf"] else f" releaser={d['releaser']}"
            learned = ""
            if "learned" in d:
                lr = d["learned"]
                learned = (
                    f" [magenta]learned r={lr['reliability']:.2f} ep={lr['episodes']}[/magenta]"
                )
            pick = " [green]◀[/green]" if chosen else ""
            label = f"[yellow]{dname}[/yellow] pf={d['pf']}{rel} ap={d['ap']}{arrow}"
            node.add(label + vals + learned + pick)
    return root


def _node_ids(data: TreeData) -> dict[tuple[str, str], str]:
    """A unique identifier for every DBM, by position (``s0_d1``): names joined with ``_``
    would merge SBM ``a``'s DBM ``b_c`` with SBM ``a_b``'s DBM ``c``."""
    return {
        (name, dname): f"s{i}_d{j}"
        for i, (name, sbm) in enumerate(data["sbms"].items())
        for j, dname in enumerate(sbm["dbms"])
    }


def render_dot(interp: Interpreter, ev: Evaluation | None = None) -> str:
    """Graphviz DOT: one cluster per SBM, DBM edges point towards the goal."""
    data = tree_data(interp, ev)
    ids = _node_ids(data)
    lines = [f'digraph "{data["task"]}" {{', "  rankdir=LR;", "  node [shape=box];"]
    for i, (name, sbm) in enumerate(data["sbms"].items()):
        lines.append(f'  subgraph "cluster_{i}" {{')
        value = f"\\nV={_fmt(sbm['value'])}" if "value" in sbm else ""
        lines.append(f'    label="SBM {name}{value}";')
        for dname, d in sbm["dbms"].items():
            vals = f"\\nV={_fmt(d['value'])} V̂={_fmt(d['passed'])}" if "value" in d else ""
            label = f"{dname}\\npf: {d['pf']}\\nap: {d['ap']}{vals}"
            style = ", style=dashed" if "learned" in d else ""
            lines.append(f'    {ids[name, dname]} [label="{label}"{style}];')
        for dname, d in sbm["dbms"].items():
            if d["next"]:
                lines.append(f"    {ids[name, dname]} -> {ids[name, d['next']]};")
        lines.append("  }")
    lines.append("}")
    return "\n".join(lines) + "\n"


def render_mermaid(interp: Interpreter, ev: Evaluation | None = None) -> str:
    """Mermaid flowchart: one subgraph per SBM."""
    data = tree_data(interp, ev)
    ids = _node_ids(data)
    lines = ["flowchart LR"]
    for i, (name, sbm) in enumerate(data["sbms"].items()):
        lines.append(f'  subgraph s{i}["SBM {name}"]')
        for dname, d in sbm["dbms"].items():
            vals = f"<br/>V={_fmt(d['value'])} V̂={_fmt(d['passed'])}" if "value" in d else ""
            label = f"{dname}<br/>pf: {d['pf']}<br/>ap: {d['ap']}{vals}"
            lines.append(f'    {ids[name, dname]}["{label}"]')
        for dname, d in sbm["dbms"].items():
            if d["next"]:
                lines.append(f"    {ids[name, dname]} --> {ids[name, d['next']]}")
        lines.append("  end")
    return "\n".join(lines) + "\n"
