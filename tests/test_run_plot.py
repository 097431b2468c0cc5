"""``run --plot`` draws the scene (arena, box, goal, dock) under the path, with a whole title
that names the start the run really began at."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from typer.testing import CliRunner

import ethobt
import ethobt.views.plots as plots
from cli import app
from ethobt.views.plots import PathRecorder, trajectory_figure
from tests.conftest import TASKS


def figure_of(name: str, start: str | None = None) -> plt.Figure:
    recorder = PathRecorder()
    result = ethobt.run(TASKS / name, start=start, observers=[recorder])
    return trajectory_figure(recorder, result, "title")


def test_the_plot_draws_the_arena_box_goal_dock_and_the_path() -> None:
    fig = figure_of("pbig.yaml", "right")
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert {"goal", "dock", "box", "box (start)", "start", "move_to_box", "push"} <= set(labels)
    plt.close(fig)


def test_the_title_is_whole_inside_the_figure() -> None:
    fig = figure_of("charging.yaml")
    title = fig.axes[0].title
    assert title.get_text() == "title\nsuccess in 47 primitives"
    fig.canvas.draw()
    box, frame = title.get_window_extent(), fig.bbox
    assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1
    plt.close(fig)


@pytest.mark.parametrize(
    ("name", "args", "named"),
    [
        ("charging.yaml", [], "charging, start low_battery"),  # the task's world.start
        ("pbig.yaml", [], "pbig, start left"),  # the world's default start
        ("pbig.yaml", ["--start", "right"], "pbig, start right"),
    ],
)
def test_run_plot_titles_the_start_the_run_began_at(
    name: str, args: list[str], named: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    titles: list[str] = []
    real = plots.trajectory_figure

    def spy(recorded: PathRecorder, result: ethobt.RunResult, title: str = "") -> plt.Figure:
        titles.append(title)
        return real(recorded, result, title)

    monkeypatch.setattr(plots, "trajectory_figure", spy)
    out = tmp_path / "p.png"
    result = CliRunner().invoke(
        app, ["run", str(TASKS / name), "--quiet", "--plot", str(out), *args]
    )
    assert result.exit_code == 0 and out.read_bytes()[:4] == b"\x89PNG"
    assert titles == [named]
