"""Markdown tables of finished ``ethobt imitate experiment`` runs (docs/reproduction-rnnpb.md).

Reads each run folder's ``summary.json`` and ``curves.npz`` and prints one row per run:
success counts (E_goal < 0.05 on every action, and by the mean over actions, eqs. 12-13),
the count at a chosen earlier iteration, the paper's count, mean final errors, the wall
time, and the developmental order (goal criterion reached before the means criterion).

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


def _rows(run: Path, early: int) -> tuple[str, str]:
    summary = json.loads((run / "summary.json").read_text())
    curves = np.load(run / "curves.npz")
    cfg = summary["config"]
    what = "arm3" if cfg["robot"] == "arm3" else f"arm2 case {cfg['case']}"
    optimizer = cfg["hyper"]["optimizer"]
    n = cfg["networks"]
    ok = summary["success"]
    success = (
        f"| {what} | {optimizer} | {cfg['iterations']:,} | **{ok['all_actions']}/{n}** "
        f"| {ok['mean_over_actions']}/{n} | {_count_at(curves, early)}/{n} "
        f"| {summary['paper_success_all_actions']}/100 | {summary['mean_final_e_goal']:.3f} "
        f"| {summary['mean_final_e_shape']:.3f} | {summary['wall_seconds']:,.0f} s |"
    )
    order = summary["developmental_order"]
    development = (
        f"| {what} | {optimizer} | {order['networks_reaching_both']} | {order['goal_first']} "
        f"| {order['same_evaluation']} | **{order['shape_first']}** | {order['goal_only']} "
        f"| {_iteration(order['median_goal_iteration'])} "
        f"/ {_iteration(order['median_shape_iteration'])} |"
    )
    return success, development


@app.command()
def main(
    runs: Annotated[list[Path], typer.Argument(help="Experiment output folders.")],
    early: Annotated[int, typer.Option(help="Earlier iteration to count successes at.")] = 8000,
) -> None:
    """Print the success table and the developmental-order table of the given runs."""
    rows = [_rows(run, early) for run in runs]
    print(
        "| movements | optimiser | iterations | every action | mean over actions "
        f"| every action at {early:,} | paper (SGD, 200k) | mean E_goal | mean E_shape "
        "| wall time |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(success for success, _ in rows))
    print()
    print(
        "| movements | optimiser | reach both | goal first | same evaluation | means first "
        "| goal only | median iteration goal / means |"
    )
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(development for _, development in rows))


if __name__ == "__main__":
    app()
