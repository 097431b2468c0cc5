"""``ethobt imitate``: train, recognize, generate, experiment, and one-line errors (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from benchmarks import rnnpb_table
from ethobt.cli.imitate import imitate_app
from ethobt.rnnpb.model_io import load_model
from ethobt.rnnpb.training import Hyper

DEMOS = Path(__file__).resolve().parent.parent / "demos"
runner = CliRunner()


def test_train_recognize_generate(tmp_path: Path) -> None:
    model = tmp_path / "arm.npz"
    res = runner.invoke(
        imitate_app,
        [
            "train",
            str(DEMOS / "arm2_case1.csv"),
            "--out",
            str(model),
            "--iterations",
            "30",
            "--networks",
            "2",
            "--optimizer",
            "adam",
            "--teacher-forcing",
        ],
    )
    assert res.exit_code == 0, res.output
    assert model.is_file() and model.with_suffix(".png").is_file()
    assert load_model(model).hyper == Hyper("adam", 1e-3, 1e-2, teacher_forcing=True)
    assert "A1: pb=[" in res.output and "B3: pb=[" in res.output
    res = runner.invoke(
        imitate_app, ["recognize", str(model), str(DEMOS / "A1.csv"), "--iterations", "20"]
    )
    assert res.exit_code == 0, res.output
    assert res.output.startswith("A1: pb=[") and "E_goal=" in res.output
    png = tmp_path / "gen.png"
    csv = tmp_path / "gen.csv"
    res = runner.invoke(
        imitate_app,
        ["generate", str(model), "--pb", "0.2,0.8", "--png", str(png), "--csv", str(csv)],
    )
    assert res.exit_code == 0, res.output
    assert png.is_file() and len(csv.read_text().splitlines()) == 51


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_text("garbage")
    cases = [
        (["recognize", str(tmp_path / "none.npz"), str(DEMOS / "A1.csv")], "no such model"),
        (["recognize", str(bad), str(DEMOS / "A1.csv")], "bad.npz: not an .npz"),
        (["generate", str(bad), "--pb", "0.5,0.5"], "bad.npz:"),
        (["train", str(DEMOS / "nothing.csv")], "no such demonstration"),
        (["experiment", "--robot", "arm9", "--networks", "1", "--iterations", "1"], "--robot"),
        (["experiment", "--protocol", "nature", "--networks", "1"], "--protocol"),
        (["experiment", "--backend", "spark", "--networks", "1"], "--backend"),
        (["experiment", "--kernel", "cuda", "--networks", "1"], "--kernel: unknown kernel"),
    ]
    broken = tmp_path / "broken.csv"
    broken.write_text("q0,q1\n0.1,zz\n")
    cases.append((["train", str(broken)], "broken.csv: line 2"))
    for args, message in cases:
        res = runner.invoke(imitate_app, args)
        assert res.exit_code == 2, (args, res.output)
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (args, res.output)
        assert "Traceback" not in res.output


def test_experiment_writes_summary_and_figures(tmp_path: Path) -> None:
    out = tmp_path / "case2"
    res = runner.invoke(
        imitate_app,
        [
            "experiment",
            "--case",
            "2",
            "--networks",
            "3",
            "--iterations",
            "20",
            "--eval-every",
            "10",
            "--checkpoints",
            "0",
            "--grid",
            "5",
            "--recognize-iterations",
            "30",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["paper_success_all_actions"] == 31
    assert summary["config"]["networks"] == 3 and summary["config"]["case"] == 2
    assert len(summary["final_e_goal"]) == 3 and len(summary["final_e_goal"][0]) == 6
    assert set(summary["checkpoints"]) == {"0", "20"}
    for name in ("errors.png", "pbmap_0.png", "pbmap_20.png", "movements_0.png", "curves.npz"):
        assert (out / name).is_file(), name
    assert "arm2-case2 (ours): " in res.output
    order = summary["developmental_order"]
    assert (f"the goal first in {order['goal_first']}, the means first in "
            f"{order['shape_first']}") in res.output  # sentences, not a raw dict
    assert "{" not in res.output.split("results in")[-1]
    table = runner.invoke(rnnpb_table.app, [str(out), "--early", "10"])
    assert table.exit_code == 0, table.output
    success_row, order_row, curve_row = (
        line for line in table.output.splitlines() if line.startswith("| arm2 case 2 | ours |")
    )
    ok = summary["success"]
    assert success_row.startswith(f"| arm2 case 2 | ours | sgd | 20 | {ok['all_actions']}/3 (")
    assert f"**{ok['recognized_all_actions']}/3**" in success_row
    assert "| 31/100 |" in success_row
    assert order_row.count("|") == 11
    assert curve_row.count("|") == 5 + len(summary["order_sensitivity"])
    assert (out / "shards").is_dir()  # finished shards, for a resumed run
