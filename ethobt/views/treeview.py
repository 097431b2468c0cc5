"""``show-tree --format svg|png``: the SBM/DBM trees drawn with matplotlib (no system graphviz).

Nodes sit where :mod:`ethobt.views.layout` puts them; with values (``--at``) each node shows
V and V̂, a lit PF (STEP = 1) is filled green, and the selected DBM and its path to the goal
(eq. (4)) are drawn thick in orange. A task of more than :data:`MAX_FIGURE_DBMS` DBMs is refused
before drawing (docs/errors.md: the figure would take minutes and be unreadable); ``--format
dot``, ``mermaid``, ``json`` and ``text`` have no such limit.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyBboxPatch  # noqa: E402

from ethobt.base.errors import LimitExceeded  # noqa: E402
from ethobt.engine.interpreter import Interpreter  # noqa: E402
from ethobt.engine.values import Evaluation  # noqa: E402
from ethobt.views.layout import selected_path, task_layout  # noqa: E402
from ethobt.views.plots import figure_bytes  # noqa: E402
from ethobt.views.render import tree_data  # noqa: E402

SELECTED = "#e8590c"
LIT = "#d3f9d8"
IDLE = "#f1f3f5"
BOX_W, BOX_H = 0.8, 0.6
#: the most DBMs drawn as svg/png (drawing takes about 30 s for 500 and 85 s for 2,000 DBMs on a
#: loaded 2-core machine, benchmarks in docs/errors.md)
MAX_FIGURE_DBMS = 1000


def render_figure(interp: Interpreter, ev: Evaluation | None = None, fmt: str = "svg") -> bytes:
    """The picture as SVG or PNG bytes."""
    count = sum(len(sbm.dbms) for sbm in interp.task.sbms.values())
    if count > MAX_FIGURE_DBMS:
        raise LimitExceeded(
            f"--format {fmt}: the task has {count:,} DBMs, more than the {MAX_FIGURE_DBMS:,} a "
            "figure is drawn for; use --format dot, mermaid, json or text"
        )
    data = tree_data(interp, ev)
    layouts = task_layout(interp.task)
    selected = data.get("selected")
    lit = {}
    if ev is not None:
        sig = ev.signals
        for name, sbm in zip(data["sbms"], interp.sbms, strict=True):
            lit[name] = [sig[k] > 0.0 for k in sbm.pf]
    rows = sum(s.rows + 1 for s in layouts)
    cols = max((s.columns for s in layouts), default=1)
    fig, ax = plt.subplots(figsize=(min(2.0 + 1.9 * cols, 60), min(1.0 + 0.9 * rows, 60)))
    top = 0.0
    for layout in layouts:
        info = data["sbms"][layout.name]
        value = f"   V_SBM = {info['value']:.3g}" if "value" in info else ""
        chosen = selected is not None and selected["sbm"] == layout.name
        ax.text(
            -0.5,
            top - 0.05,
            f"SBM {layout.name}{value}",
            fontsize=10,
            weight="bold",
            color=SELECTED if chosen else "black",
            va="bottom",
        )
        dbm = selected["dbm"] if selected is not None and chosen else None
        start = None if dbm is None else layout.names.index(dbm)
        path = set(selected_path(layout.child, start))
        for i, name in enumerate(layout.names):
            x, y = layout.x[i], top + 0.5 + layout.y[i]
            c = layout.child[i]
            if c >= 0:
                on = i in path
                ax.annotate(
                    "",
                    xy=(layout.x[c] - BOX_W / 2, top + 0.5 + layout.y[c]),
                    xytext=(x + BOX_W / 2, y),
                    arrowprops={
                        "arrowstyle": "->",
                        "lw": 2.5 if on else 1,
                        "color": SELECTED if on else "#868e96",
                    },
                )
            d = info["dbms"][name]
            fill = LIT if layout.name in lit and lit[layout.name][i] else IDLE
            edge, width = (SELECTED, 2.5) if i in path else ("#495057", 1.0)
            ax.add_patch(
                FancyBboxPatch(
                    (x - BOX_W / 2, y - BOX_H / 2),
                    BOX_W,
                    BOX_H,
                    boxstyle="round,pad=0.02",
                    fc=fill,
                    ec=edge,
                    lw=width,
                )
            )
            text = name if "value" not in d else f"{name}\nV={d['value']:.3g} V̂={d['passed']:.3g}"
            ax.text(x, y, text, ha="center", va="center", fontsize=7)
        top += layout.rows + 1
    ax.set_xlim(-0.6, cols - 0.4)
    ax.set_ylim(top, -0.2)
    ax.set_axis_off()
    ax.set_title(
        f"{data['task']}"
        + (f": selected {selected['sbm']} / {selected['dbm']}" if selected else ""),
        fontsize=11,
    )
    return figure_bytes(fig, fmt, 100, bbox_inches="tight")
