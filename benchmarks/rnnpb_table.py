"""Markdown tables of finished ``ethobt imitate experiment`` runs (docs/reproduction-rnnpb.md).

Reads each run folder's ``summary.json`` and ``curves.npz`` and prints one row per run:
success counts (E_goal < 0.05 on every action, eqs. 12-13) at the curves' last
evaluation (learned PBs; under the paper protocol refined by a few eq. (10) steps) and
from the PBs recognised by eq. (10) from a grid of starts, with their 95 % Wilson
intervals, the count at a chosen earlier iteration, the paper's count, how many actions
the failed networks miss, and the developmental order with one threshold for goal and
means, plus its sensitivity curve (share of networks that learn the goal first, per
threshold).

    python benchmarks/rnnpb_table.py results/arm2-case2-sgd-200k results/arm3-sgd-200k
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from ethobt.rnnpb.metrics import successful

app = typer.Typer(add_completion=False)


def _count_at(curves: np.lib.npyio.NpzFile, iteration: int) -> str:
    """Networks with E_goal < 0.05 on every action at ``iteration`` ('–' if not evaluated)."""
    hits = np.flatnonzero(curves["iterations"] == iteration)
    return "–" if hits.size == 0 else str(int(successful(curves["e_goal"][hits[0]]).sum()))


def _iteration(value: float | None) -> str:
    return "–" if value is None else f"{value:,.0f}"


def _interval(summary: dict, key: str) -> str:
    low, high = summary["success_interval_95"][key]
    return f"{low:.0f}–{high:.0f}"


def _rows(run: Path, early: int) -> tuple[str, str, str]:
    summary = json.loads((run / "summary.json").read_text())
    curves = np.load(run / "curves.npz")
    cfg = summary["config"]
    what = "arm3" if cfg["robot"] == "arm3" else f"arm2 case {cfg['case']}"
    head = f"| {what} | {cfg['protocol']} | {cfg['hyper']['optimizer']} | {cfg['iterations']:,} "
    n = cfg["networks"]
    ok = summary["success"]
    missed = summary["recognized_failures_missed_actions"]
    recognized = ok["recognized_all_actions"]
    success = (
        f"{head}| {ok['all_actions']}/{n} ({_interval(summary, 'all_actions')}) "
        f"| **{recognized}/{n}** ({_interval(summary, 'recognized_all_actions')}) "
        f"| {_count_at(curves, early)}/{n} | {summary['paper_success_all_actions']}/100 "
        f"| {' '.join(str(v) for v in missed[1:])} "
        f"| {summary['mean_final_e_goal']:.3f} | {summary['mean_final_e_shape']:.3f} "
        f"| {summary['wall_seconds']:,.0f} s |"
    )
    order = summary["developmental_order"]
    development = (
        f"{head}| {order['threshold']} | {order['reaching_both']} | **{order['goal_first']}** "
        f"| {order['same_evaluation']} | {order['shape_first']} "
        f"| {_iteration(order['median_goal_iteration'])} "
        f"/ {_iteration(order['median_shape_iteration'])} |"
    )
    curve = " | ".join(
        f"{row['goal_first_share']:.2f} ({row['shape_first']})"
        for row in summary["order_sensitivity"]
    )
    return success, development, f"{head}| {curve} |"


@app.command()
def main(
    runs: Annotated[list[Path], typer.Argument(help="Experiment output folders.")],
    early: Annotated[int, typer.Option(help="Earlier iteration to count successes at.")] = 8000,
) -> None:
    """Print the success, developmental-order and sensitivity tables of the given runs."""
    rows = [_rows(run, early) for run in runs]
    head = "| movements | protocol | optimiser | iterations "
    print(
        f"{head}| every action, curves' last evaluation (95 %) "
        "| every action, recognised PBs (95 %) "
        f"| curves at {early:,} | paper (SGD, 200k) "
        "| failed networks missing 1, 2, ... actions | mean E_goal | mean E_shape | wall time |"
    )
    print("|---" * 12 + "|")
    print("\n".join(row[0] for row in rows))
    print()
    print(
        f"{head}| threshold | reach both | goal first | same evaluation | means first "
        "| median iteration goal / means |"
    )
    print("|---" * 10 + "|")
    print("\n".join(row[1] for row in rows))
    print()
    summary = json.loads((runs[0] / "summary.json").read_text())
    thresholds = " | ".join(str(row["threshold"]) for row in summary["order_sensitivity"])
    print(f"{head}| share goal first (networks means first) at threshold {thresholds} |")
    print("|---" * (4 + len(summary["order_sensitivity"])) + "|")
    print("\n".join(row[2] for row in rows))


if __name__ == "__main__":
    app()
