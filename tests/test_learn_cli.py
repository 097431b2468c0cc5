"""`ethobt learn`: dry run, write-back of a policy table, --resume, and one-line bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from typer.testing import CliRunner

from cli import app
from ethobt.base.errors import EXIT_BAD_INPUT, EXIT_NOT_WRITTEN
from ethobt.dsl.loading import load_task
from ethobt.engine.kinds.policy import PolicyPattern
from tests.conftest import TASKS


def invoke(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


def copy(tmp_path: Path, name: str = "pbig_learn.yaml") -> Path:
    path = tmp_path / name
    shutil.copy(TASKS / name, path)
    return path


def test_dry_run_prints_the_check_and_the_diff_and_writes_nothing(tmp_path: Path) -> None:
    path = copy(tmp_path)
    code, out, _ = invoke("learn", str(path), "--ap", "turn", "--seed", "3", "--dry-run")
    assert code == 0, out
    assert "stopping rule met: every start reaches the goal (left 8/8, right 8/8" in out
    assert f"--- {path}" in out and "+    policy:" in out and "-    rules:" in out
    assert path.read_text() == (TASKS / "pbig_learn.yaml").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pbig_learn.yaml"]


def test_learn_stops_at_the_rule_writes_policy_and_ltm_and_resumes(tmp_path: Path) -> None:
    path = copy(tmp_path)
    code, out, _ = invoke("learn", str(path), "--ap", "move_to_box", "--seed", "2")
    assert code == 0, out
    assert "stopping rule met" in out and "wrote" in out
    ap = load_task(path).task.action_patterns["move_to_box"]
    assert isinstance(ap, PolicyPattern) and ap.policy.state == "fig11" and ap.policy.table
    assert ap.policy.unseen == "nearest"
    assert (tmp_path / "pbig_learn.yaml.bak").read_text() == (TASKS / "pbig_learn.yaml").read_text()
    assert not list(tmp_path.glob("*.png"))  # a plot only with --plot
    saved = json.loads((tmp_path / "pbig_learn.ltm.json").read_text())
    first = saved["learners"]["ap:move_to_box"]["episodes"]
    assert 1 <= first < load_task(path).task.learning.episodes  # stopped well before the budget
    again = ("--ap", "move_to_box", "--episodes", "2", "--seed", "2", "--resume")
    code, out, _ = invoke("learn", str(path), *again, "--plot", str(tmp_path / "curve.png"))
    assert code == 0, out
    saved = json.loads((tmp_path / "pbig_learn.ltm.json").read_text())
    assert first < saved["learners"]["ap:move_to_box"]["episodes"] <= first + 2
    assert load_task(path).document.text.count("move_to_box:\n    policy:") == 1
    assert (tmp_path / "curve.png").read_bytes()[:4] == b"\x89PNG"


def test_nothing_learned_says_why_and_leaves_the_file_unchanged(tmp_path: Path) -> None:
    path = copy(tmp_path)
    code, out, _ = invoke("learn", str(path), "--ap", "turn", "--episodes", "2", "--seed", "0")
    assert code == 1
    assert "no episode with 'turn' learning reached the task's goal" in out
    assert "nothing to write. Try a larger --episodes budget" in out
    assert path.read_text() == (TASKS / "pbig_learn.yaml").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pbig_learn.yaml"]


def test_a_task_that_would_do_worse_is_written_only_with_force(tmp_path: Path) -> None:
    path = copy(tmp_path)
    args = ("learn", str(path), "--ap", "turn", "--episodes", "2", "--seed", "4")
    code, out, _ = invoke(*args)
    assert code == 1 and "budget of 2 spent" in out
    assert "not written: the learned task reaches its goal in" in out and "--force" in out
    assert path.read_text() == (TASKS / "pbig_learn.yaml").read_text()
    code, out, _ = invoke(*args, "--force")
    assert code == 0 and "wrote" in out
    assert isinstance(load_task(path).task.action_patterns["turn"], PolicyPattern)


def test_a_learned_file_no_better_than_the_file_is_not_written_unless_forced(
    tmp_path: Path,
) -> None:
    """Issue 23's reproduction: 0/12 learned against 0/12 as read is a tie, not a help (seed 3
    in the issue; seed 5 since the remembered box follows a push, which changed the episodes)."""
    path = copy(tmp_path, "pbig_charging_learn.yaml")
    args = ("learn", str(path), "--sbm", "pbig", "--episodes", "10", "--seed", "5")
    code, out, _ = invoke(*args)
    assert code == EXIT_NOT_WRITTEN != EXIT_BAD_INPUT
    refusal = [line for line in out.splitlines() if "not written" in line]
    assert refusal == [
        f"{path}: not written: the learned task reaches its goal in 0/12 runs, the file as it "
        "is in 0/12; it is written only if it reaches the goal in more runs or in all. "
        "Try a larger --episodes budget, another --seed, or --resume to go on learning. "
        "(--force writes it anyway)"
    ]
    assert path.read_text() == (TASKS / "pbig_charging_learn.yaml").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pbig_charging_learn.yaml"]
    code, out, _ = invoke(*args, "--force")
    assert code == 0 and "wrote" in out
    assert path.read_text() != (TASKS / "pbig_charging_learn.yaml").read_text()


def test_two_sbms_learn_at_once_with_every_sbm_competing(tmp_path: Path) -> None:
    """Sec. 5.5's setting: PBIG and charging learn in the same episodes; both are written."""
    path = copy(tmp_path, "pbig_charging_learn.yaml")
    code, out, _ = invoke("learn", str(path), "--sbm", "pbig", "--sbm", "charging", "--seed", "0")
    assert code == 0, out
    assert "sbm pbig+charging (sprl):" in out and "stopping rule met" in out
    sbms = load_task(path).task.sbms
    assert sbms["pbig"].dbms and sbms["charging"].dbms
    assert any(d.ap == "charge" for d in sbms["charging"].dbms)
    saved = json.loads((tmp_path / "pbig_charging_learn.ltm.json").read_text())
    assert sorted(saved["learners"]) == ["sbm:charging", "sbm:pbig"]
    assert saved["learners"]["sbm:charging"]["episodes"] >= 1  # closed at 'charged', mid-run


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path) -> None:
    path = copy(tmp_path)
    cases = [
        (["--ap", "fly"], f"{path}: unknown action pattern 'fly'"),
        ([], f"{path}: give exactly one of --ap and --sbm"),
        (["--ap", "push", "--compete"], f"{path}: --compete is for --sbm"),
        (["--ap", "push", "--method", "sarsa"], "--method: unknown method 'sarsa'"),
        (["--ap", "push", "--start", "moon"], f"{path}: unknown start configuration 'moon'"),
        (["--ap", "push", "--resume"], f"{path}: nothing saved for 'ap:push'"),
        (["--sbm", "pbig"], f"{path}: SBM 'pbig' needs 'goal' and 'learn: {{pfs, aps}}'"),
    ]
    for extra, message in cases:
        code, _, err = invoke("learn", str(path), *extra, "--episodes", "1")
        assert code == 2, (extra, err)
        assert err.startswith(message), (extra, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    broken = tmp_path / "broken.yaml"
    broken.write_text("ethobt: 1\nname: x\nsbms: {s: {goal: nope}}\n")
    code, _, err = invoke("learn", str(broken), "--sbm", "s")
    assert code == 2 and err.startswith(f"{broken}:3:")
