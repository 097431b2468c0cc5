"""Learning while a task runs: ``ethobt run TASK --learn SBM`` / ``--learn-ap NAME``
(ethobt/learning/online.py, docs/online-learning.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import ethobt
from ethobt.dsl.loading import load_task
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.settings import RunSettings
from ethobt.learning.online import OnlineRun, learn_online
from ethobt.learning.runner import alone
from ethobt.learning.verify import check_seeds, verify, world_starts
from tests.conftest import ROOT, TASKS, terminated

LEARN = TASKS / "pbig_charging_learn.yaml"


def _copy(tmp_path: Path, source: Path = LEARN, text: str | None = None) -> Path:
    path = tmp_path / source.name
    path.write_text(source.read_text() if text is None else text)
    return path


def _online(path: Path, budget: int, **options: object) -> OnlineRun:
    loaded = load_task(path)
    settings = RunSettings.resolve(loaded.task, validated=loaded.world_params)
    world = ethobt.make_world(loaded.task, settings)
    try:
        return learn_online(loaded, world, budget=budget, **options)  # type: ignore[arg-type]
    finally:
        world.close()


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cli", *args], cwd=ROOT, capture_output=True, text=True,
        timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip


def test_run_learn_writes_dbms_that_reach_the_goal_from_every_start(tmp_path: Path) -> None:
    path = _copy(tmp_path)
    done = _cli("run", str(path), "--learn", "pbig", "--max-steps", "3000")
    assert done.returncode in (0, 1), done.stderr
    assert f"wrote {path} at primitive " in done.stdout, done.stdout
    learned = load_task(path)
    assert [d.ap for d in learned.task.sbms["pbig"].dbms]  # the learned DBMs are in the file
    greedy = Interpreter(alone(learned.task, "pbig"), tmp_path)
    world = ethobt.make_world(learned.task, RunSettings.resolve(learned.task))
    starts, seeds = world_starts(learned.task), check_seeds(learned.task.learning.check_seeds)
    check = verify(greedy, world, starts, seeds, until=["box_in_goal"])
    assert check.complete, str(check)
    saved = json.loads(path.with_name("pbig_charging_learn.ltm.json").read_text())
    assert saved["learners"]["sbm:pbig"]["ltm"]["tuples"]
    assert saved["online"]["sbm:pbig"]["written"]


def test_a_write_comes_only_after_confirm_goals_in_a_row_by_the_learned_dbms_alone(
    tmp_path: Path,
) -> None:
    run = _online(_copy(tmp_path), 3000, sbm="pbig", seed=2)
    assert run.writes and run.confirm == 12  # 3 check seeds x 4 starts
    numbers = [i.number for i in run.instances]
    for write in run.writes:
        at = numbers.index(write.instance)
        before = run.instances[at - run.confirm + 1 : at + 1]
        assert len(before) == run.confirm
        assert all(i.mode == "exploit" and i.success and i.explored == 0 for i in before)
    # Fig. 5: an instance exploits the learned DBMs where released and explores elsewhere
    assert any(i.mode == "exploit" and i.explored > 0 for i in run.instances)
    assert any(i.mode == "explore" for i in run.instances)


def test_a_short_budget_writes_nothing_into_the_task_but_keeps_the_learner(
    tmp_path: Path,
) -> None:
    path = _copy(tmp_path)
    before = path.read_bytes()
    run = _online(path, 400, sbm="pbig", seed=0)
    assert not run.writes and path.read_bytes() == before
    assert run.primitives == 400
    saved = json.loads(path.with_name("pbig_charging_learn.ltm.json").read_text())
    assert saved["learners"]["sbm:pbig"]["episodes"] == len(run.instances)


def test_on_a_robot_each_run_is_one_instance_and_the_record_lives_on_between_runs(
    tmp_path: Path,
) -> None:
    """A world with no starts to put it back to (``starts=[]``): one instance per run."""
    path = _copy(tmp_path)
    runs = [_online(path, 600, sbm="pbig", seed=0, starts=[], confirm=2) for _ in range(12)]
    assert all(len(r.instances) == 1 for r in runs)
    numbers = [r.instances[0].number for r in runs]
    assert numbers == list(range(12))  # the count goes on in TASK.ltm.json
    records = [r.instances[0].record for r in runs]
    written = [k for k, r in enumerate(runs) if r.writes]
    assert written, records
    assert records[written[0]] >= 2 and records[written[0] - 1] >= 1
    assert load_task(path).task.sbms["pbig"].dbms


def test_run_learn_ap_writes_a_policy_that_reaches_the_goal(tmp_path: Path) -> None:
    path = _copy(tmp_path, TASKS / "pbig_learn.yaml")
    run = _online(path, 8000, ap="move_to_box", seed=0)
    assert run.writes, [(i.mode, i.success) for i in run.instances[:20]]
    policy = load_task(path).task.action_patterns["move_to_box"]
    assert getattr(policy, "policy", None) is not None


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--learn", "nope"], "unknown SBM 'nope'"),
        (["--learn-ap", "nope"], "unknown action pattern 'nope'"),
        (["--learn", "pbig", "--learn-ap", "turn"], "give one of --learn and --learn-ap"),
        (["--learn", "pbig", "--trace", "t.jsonl"], "--learn runs the task alone: drop --trace"),
    ],
)
def test_bad_learn_options_are_one_line_naming_the_file_with_exit_2(
    tmp_path: Path, args: list[str], says: str
) -> None:
    path = _copy(tmp_path)
    before = path.read_bytes()
    done = _cli("run", str(path), *args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: ") and says in lines[0], lines
    assert path.read_bytes() == before
    assert not path.with_name("pbig_charging_learn.ltm.json").exists()


def test_learn_on_a_task_without_learnable_parts_is_one_line_with_exit_2() -> None:
    done = _cli("run", str(TASKS / "pbig.yaml"), "--learn", "pbig")
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"{TASKS / 'pbig.yaml'}: SBM 'pbig' needs 'goal' and 'learn: {{pfs, aps}}' to learn DBMs"
    )


def _learning_process(path: Path) -> subprocess.Popen[str]:
    """``run --learn`` on ``path``, once it is learning (its first save is on disk)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cli", "run", str(path), "--learn", "pbig", "--max-steps",
         "100000"],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _until(lambda: path.with_name("pbig_charging_learn.ltm.json").exists(), proc)
    return proc


def _until(condition: Callable[[], bool], proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + 120
    while not condition() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)


def _terminate(proc: subprocess.Popen[str], path: Path) -> str:
    """SIGTERM, then the task file, which must be whole (it loads), as must the LTM file."""
    err = terminated(proc)
    assert proc.returncode == 143, err
    load_task(path)
    json.loads(path.with_name("pbig_charging_learn.ltm.json").read_text())
    return path.read_text()


def test_sigterm_during_run_learn_leaves_the_task_file_old_or_new_and_whole(
    tmp_path: Path,
) -> None:
    (tmp_path / "ref").mkdir()
    reference = _copy(tmp_path / "ref")
    _online(reference, 3000, sbm="pbig", seed=0)
    old, new = LEARN.read_text(), reference.read_text()
    assert old != new
    (tmp_path / "first").mkdir()
    path = _copy(tmp_path / "first")
    proc = _learning_process(path)
    clock = time.monotonic()
    _until(lambda: path.read_text() != old, proc)
    to_write = time.monotonic() - clock  # from the first save to the task's write, here
    assert _terminate(proc, path) == new
    seen = {True}
    for k, fraction in enumerate((0.0, 0.5, 0.9, 1.0, 1.1, 2.0)):  # kills around the write
        (tmp_path / f"kill{k}").mkdir()
        path = _copy(tmp_path / f"kill{k}")
        proc = _learning_process(path)
        time.sleep(fraction * to_write)
        text = _terminate(proc, path)
        assert text in (old, new), f"killed {fraction} x {to_write:.2f} s in: neither old nor new"
        seen.add(text == new)
    assert seen == {True, False}  # the kills landed before the write and after it


def test_run_learn_over_ros2_against_the_sim_node_learns_what_it_learns_directly(
    tmp_path: Path,
) -> None:
    """One instance on the robot (nothing resets it): the learner's state afterwards equals
    that of the same instance run directly in the kinematic world."""
    pytest.importorskip("rclpy")
    from tests.test_ros2_sim import RATE, sim
    from tests.test_ros2_sim import ethobt as over_ros2

    kinematic = "world: {name: pbig_charging, backend: kinematic, seed: 0, max_steps: 600}"
    robot = (
        f"world: {{name: pbig_charging, backend: ros2, max_steps: 600, params: {{rate: {RATE}}}}}"
    )
    assert kinematic in LEARN.read_text()
    (tmp_path / "ros2").mkdir()
    (tmp_path / "direct").mkdir()
    path = _copy(tmp_path / "ros2", text=LEARN.read_text().replace(kinematic, robot))
    with sim("left"):
        done = over_ros2("run", str(path), "--learn", "pbig", "--max-steps", "600")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 instance in " in done.stdout, done.stdout
    direct = _copy(tmp_path / "direct")
    run = _online(direct, 600, sbm="pbig", seed=0, starts=[])
    assert len(run.instances) == 1 and run.instances[0].success
    state = [
        json.loads(p.with_name("pbig_charging_learn.ltm.json").read_text()) for p in (path, direct)
    ]
    assert state[0]["learners"] == state[1]["learners"]
    assert state[0]["online"] == state[1]["online"]


def test_run_learn_in_the_bullet_world_learns_and_keeps_its_record(tmp_path: Path) -> None:
    """Short (bullet steps some 50 primitives per CPU second here): the instances run and
    the learner and the record are saved; docs/online-learning.md has a measured longer run."""
    path = _copy(tmp_path)
    done = _cli("run", str(path), "--world", "bullet", "--learn", "pbig", "--max-steps", "150")
    assert done.returncode in (0, 1), done.stderr
    assert "in 150 primitives" in done.stdout, done.stdout
    saved = json.loads(path.with_name("pbig_charging_learn.ltm.json").read_text())
    record = saved["online"]["sbm:pbig"]
    assert record["instances"] == saved["learners"]["sbm:pbig"]["episodes"] >= 1


def test_the_online_learning_benchmark_quick_prints_its_figures_and_one_record_per_seed(
    tmp_path: Path,
) -> None:
    out = tmp_path / "runs.jsonl"
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "online_learning.py"), "--quick", "--json",
         str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "wrote a tree that reaches the goal from every start: " in done.stdout
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["seed"] for r in rows] == [0, 1] and all(r["budget"] == 1500 for r in rows)
    for r in rows:
        assert r["every_start"] == (r["primitives_to_working_write"] is not None)
        assert all(w <= 1500 for w in r["writes"])
