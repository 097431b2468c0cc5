"""The page's tick as text, rendered by the server into ``/`` (issue 25, item 7).

The tree and the arena are canvases, and the page's script gets the ticks after the page has
loaded; so that ``chromium --headless --dump-dom`` and a screen reader see the run without
waiting, ``/`` comes with the tick it was loaded at written out: the selected path, a table of
every SBM's eq. (5) terms and one table per SBM of its DBMs' V, V̂, STEP and released
(eqs. 1, 2). The script keeps the same elements (``#path-text``, ``#sbm-table``,
``#dbm-tables``) up to date afterwards. Every string from the trace is escaped; a value of an
unexpected type is shown as its text, never trusted as markup.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from html import escape

#: Where index.html takes the rendered tick.
PLACEHOLDER = "<!-- values -->"
#: The elements the script fills, before any tick.
EMPTY = '<p id="path-text">no tick yet</p><table id="sbm-table"></table><div id="dbm-tables"></div>'


def fmt(value: object) -> str:
    """A value as the page shows it: 3 decimals (none from 100 up), else its text; escaped."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return escape("–" if value is None else str(value))
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3f}"


def plain(value: object) -> str:
    """A count or a flag (tick, STEP, released) as its text; escaped."""
    return escape("–" if value is None else str(value))


def _row(name: object, cells: Sequence[str]) -> str:
    tds = "".join(f"<td>{c}</td>" for c in cells)
    return f'<tr><th scope="row">{escape(str(name))}</th>{tds}</tr>'


def _head(*names: str) -> str:
    return "<thead><tr>" + "".join(f'<th scope="col">{n}</th>' for n in names) + "</tr></thead>"


def _dict(data: object, key: str) -> Mapping[str, object]:
    value = data.get(key) if isinstance(data, Mapping) else None
    return value if isinstance(value, Mapping) else {}


def _list(data: Mapping[str, object], key: str) -> Sequence[object]:
    value = data.get(key)
    return value if isinstance(value, list) else []


def _at(values: Sequence[object], i: int) -> object:
    return values[i] if i < len(values) else None


def path_to_goal(structure: Mapping[str, object], dbm: object) -> list[str]:
    """The DBMs from ``dbm`` along ``next`` to the goal (stops at a cycle)."""
    names, nexts = _list(structure, "dbms"), _list(structure, "next")
    link = {str(n): _at(nexts, i) for i, n in enumerate(names)}
    path: list[str] = []
    while dbm is not None and str(dbm) in link and str(dbm) not in path:
        path.append(str(dbm))
        dbm = link[str(dbm)]
    return path


def render(header: Mapping[str, object], line: Mapping[str, object] | None) -> str:
    """The ``#values`` section's content for ``line`` (None: no tick yet)."""
    if line is None:
        return EMPTY
    selected, structures = _dict(line, "selected"), _dict(header, "sbms")
    sbm, dbm = selected.get("sbm"), selected.get("dbm")
    path = path_to_goal(_dict(structures, str(sbm)), dbm)
    text = f"tick {plain(line.get('tick'))}: SBM {fmt(sbm)}, DBM {fmt(dbm or '(explore)')}"
    if path:
        text += f" (path to the goal: {' → '.join(escape(p) for p in path)})"
    action = selected.get("action")
    action = "joints" if isinstance(action, list) else action
    text += f", AP {fmt(selected.get('ap') or '(learner)')}, action {fmt(action)}"
    text += f" [{fmt(selected.get('reason'))}]"
    terms, columns = _dict(line, "sbms"), _dict(line, "dbms")
    rows = []
    for name in structures:
        v = _dict(terms, name)
        cells = [fmt(v.get(k)) for k in ("V", "drives", "perception", "effect")]
        rows.append(_row(name, [*cells, "selected" if name == sbm else ""]))
    parts = [
        f'<p id="path-text">{text}</p>',
        '<table id="sbm-table"><caption>V_SBM of every SBM (eq. 5: drives + perception + effect)'
        f"</caption>{_head('SBM', 'V_SBM', 'drives', 'perception', 'effect', 'selected')}"
        f"<tbody>{''.join(rows)}</tbody></table>",
        '<div id="dbm-tables">',
    ]
    for name in structures:
        parts.append(
            _dbm_table(
                name,
                _dict(structures, name),
                _dict(columns, name),
                path if name == sbm else [],
                dbm,
            )
        )
    parts.append("</div>")
    return "".join(parts)


def _dbm_table(
    name: str,
    structure: Mapping[str, object],
    cols: Mapping[str, object],
    path: list[str],
    dbm: object,
) -> str:
    v, hat, step, rel = (_list(cols, k) for k in ("V", "V_hat", "STEP", "released"))
    nexts = _list(structure, "next")
    rows = []
    for i, n in enumerate(_list(structure, "dbms")):
        on = ("selected" if str(n) == dbm else "yes") if str(n) in path else ""
        goal = _at(nexts, i)
        cells = [fmt(_at(v, i)), fmt(_at(hat, i)), plain(_at(step, i)), plain(_at(rel, i))]
        rows.append(_row(n, [*cells, fmt("(goal)" if goal is None else goal), on]))
    head = _head("DBM", "V", "V̂", "STEP", "released", "next", "on selected path")
    return (
        f'<table class="dbm-table" data-sbm="{escape(name)}"><caption>DBMs of SBM {escape(name)}'
        f" (eqs. 1, 2)</caption>{head}<tbody>{''.join(rows)}</tbody></table>"
    )
