"""Tasks over ``--world ros2`` against ``ethobt ros2 sim`` run as a separate process on
loopback (a ROS domain of this test run's own, discovery limited to the machine), and what
happens when the sim node dies mid-run. Every process started here is stopped (its process
group), pass or fail."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from ethobt.base.errors import EXIT_SILENT
from ethobt.traces.reader import read_trace
from tests.conftest import ROOT, TASKS

pytest.importorskip("rclpy")

#: ticks per second in these tests: quicker than the tasks' 10 Hz, slow enough for 2 busy cores
RATE = 20

#: ROS 2 on loopback only, in a domain of this test run's own (0..101 is always valid)
ENV = {
    **os.environ,
    "PYTHONPATH": str(ROOT),
    "ROS_DOMAIN_ID": str(1 + os.getpid() % 100),
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
}
ENV.pop("ROS_LOCALHOST_ONLY", None)
ENV.pop("ROS_STATIC_PEERS", None)


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@contextmanager
def sim(start: str, *extra: str) -> Iterator[subprocess.Popen[str]]:
    """``ethobt ros2 sim`` in a process group of its own, once it says it runs."""
    command = ["ros2", "sim", "--start", start, "--rate", str(RATE), *extra]
    proc = subprocess.Popen(
        [sys.executable, "-m", "cli", *command],
        cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        assert line.startswith("ethobt ros2 sim: "), line + proc.stderr.read()
        yield proc
    finally:
        _stop(proc)


def _task(tmp_path: Path, name: str, more: str = "") -> Path:
    """A copy of a shipped ros2 task at this test's rate (the file is otherwise unchanged)."""
    text = (TASKS / name).read_text()
    assert "params: {rate: 10}" in text
    path = tmp_path / name
    path.write_text(text.replace("params: {rate: 10}", f"params: {{rate: {RATE}{more}}}"))
    return path


def ethobt(*args: str, timeout: float = 180) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cli", *args], cwd=ROOT, env=ENV, capture_output=True,
        text=True, timeout=timeout, start_new_session=True,
    )  # fmt: skip


def primitives(out: str) -> int:
    found = re.search(r"^success: .* after (\d+) primitives$", out, re.MULTILINE)
    assert found, out
    return int(found.group(1))


CASES = [("pbig", "left"), ("pbig", "right"), ("pbig_charging", "left"),
         ("pbig_charging", "right"), ("pbig_charging", "low_battery"),
         ("pbig_charging", "docked")]  # fmt: skip


@pytest.mark.parametrize(("task", "start"), CASES)
def test_a_task_over_ros2_reaches_the_goal_in_as_many_primitives_as_directly(
    tmp_path: Path, task: str, start: str
) -> None:
    direct = ethobt("run", str(TASKS / f"{task}.yaml"), "--start", start, "--quiet")
    assert direct.returncode == 0, direct.stdout + direct.stderr
    trace = tmp_path / "t.jsonl"
    with sim(start):
        over = ethobt("run", str(_task(tmp_path, f"{task}_ros2.yaml")), "--quiet",
                      "--trace", str(trace))  # fmt: skip
    assert over.returncode == 0, over.stdout + over.stderr
    assert primitives(over.stdout) == primitives(direct.stdout)
    assert read_trace(trace).result["success"]  # type: ignore[index]


def test_a_dead_sim_node_ends_the_run_with_one_line_naming_the_silent_topic(
    tmp_path: Path,
) -> None:
    trace = tmp_path / "t.jsonl"
    task = TASKS / "pbig_charging_ros2.yaml"  # at its own 10 Hz: some 7 s to the goal
    with sim("left", "--rate", "10") as node:
        run = subprocess.Popen(
            [sys.executable, "-m", "cli", "run", str(task), "--quiet", "--trace", str(trace)],
            cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        try:
            # well into the run (it takes some 20 s at this rate): a fixed sleep was not
            # enough under load (a fresh-clone CI run at load 9 killed the node before tick 1)
            deadline = time.monotonic() + 60
            while _written(trace) < 8 and run.poll() is None and time.monotonic() < deadline:
                time.sleep(0.1)
            assert run.poll() is None, run.communicate()
            os.killpg(node.pid, signal.SIGKILL)
            node.wait(timeout=10)
            out, err = run.communicate(timeout=60)
        finally:
            _stop(run)
    assert run.returncode == EXIT_SILENT, out + err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no fresh message on /" in lines[0], err
    recorded = read_trace(trace)
    assert recorded.result is not None and recorded.result["reason"] == "silent"
    assert len(recorded.ticks) > 5
    assert f"after {len(recorded.ticks)} primitives" in lines[0]


def _written(trace: Path) -> int:
    """The lines written so far to a trace that is being written: to its temporary, which
    becomes the trace when the run ends (ethobt.base.fileio.open_atomic)."""
    return sum(part.read_bytes().count(b"\n") for part in trace.parent.glob(f".{trace.name}.*"))


def test_with_use_sim_time_the_task_ticks_on_the_sims_clock(tmp_path: Path) -> None:
    direct = ethobt("run", str(TASKS / "pbig.yaml"), "--start", "right", "--quiet")
    with sim("right", "--sim-time"):
        over = ethobt("run", str(_task(tmp_path, "pbig_ros2.yaml", ", use_sim_time: true")),
                      "--quiet")  # fmt: skip
    assert over.returncode == 0, over.stdout + over.stderr
    assert primitives(over.stdout) == primitives(direct.stdout)


def test_without_a_robot_the_run_ends_silent_at_once_and_names_a_topic(tmp_path: Path) -> None:
    task = _task(tmp_path, "pbig_ros2.yaml", ", silence: 0.5")
    trace = tmp_path / "t.jsonl"
    done = ethobt("run", str(task), "--quiet", "--trace", str(trace), timeout=60)
    assert done.returncode == EXIT_SILENT, done.stdout + done.stderr
    assert "no fresh message on /detections/box" in done.stderr
    assert read_trace(trace).result["reason"] == "silent"  # type: ignore[index]


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--param", "motion_noise=-1"], "--param motion_noise: Input should be greater"),
        (["--param", "motion_noise"], "--param: expected KEY=VALUE"),
        (["--world", "arm"], "does not report the contract's percepts"),
        (["--start", "nowhere"], "unknown start 'nowhere'"),
    ],
)
def test_a_bad_sim_option_is_one_line_with_exit_status_2(args: list[str], says: str) -> None:
    done = ethobt("ros2", "sim", *args, timeout=60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert says in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_replay_check_of_a_ros2_mcap_trace_passes_against_a_fresh_sim_node(
    tmp_path: Path,
) -> None:
    pytest.importorskip("mcap_ros2")
    trace = tmp_path / "t.mcap"
    task = _task(tmp_path, "pbig_ros2.yaml")
    with sim("right"):
        assert ethobt("run", str(task), "--quiet", "--trace", str(trace)).returncode == 0
    with sim("right"):
        checked = ethobt("replay", str(trace), "--check")
    assert checked.returncode == 0, checked.stdout + checked.stderr
    ticks = len(read_trace(trace).ticks)
    assert f"gives the same {ticks} ticks" in checked.stdout.replace("\n", " ")


def test_observe_ros2_publishes_each_ticks_trace_line_on_the_tick_topic(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION"):
        monkeypatch.setenv(name, ENV[name])
    from ethobt.ros2 import contract
    from ethobt.ros2.node import OwnNode, qos

    own = OwnNode("listener")
    got: list[dict[str, object]] = []
    string = contract.message_class("std_msgs/msg/String")
    own.node.create_subscription(
        string, "/ethobt/tick", lambda m: got.append(json.loads(m.data)), qos(depth=1000)
    )
    trace = tmp_path / "t.jsonl"
    task = _task(tmp_path, "pbig_ros2.yaml")
    try:
        with sim("left"):
            run = subprocess.Popen(
                [sys.executable, "-m", "cli", "run", str(task), "--quiet", "--observe", "ros2",
                 "--trace", str(trace)],
                cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                start_new_session=True,
            )  # fmt: skip
            try:
                own.spin_until(lambda: run.poll() is not None, timeout=120)
                own.spin_until(lambda: False, timeout=1.0)  # the last ticks in flight
            finally:
                _stop(run)
    finally:
        own.close()
    assert run.returncode == 0, run.communicate()
    recorded = read_trace(trace).ticks
    # a subscriber may miss the first ticks (discovery: 43 of 70 at load 9); after that it
    # sees every one, to the last
    numbers = [int(line["tick"]) for line in got]  # type: ignore[call-overload]
    assert numbers == list(range(numbers[0], len(recorded))) and len(numbers) >= 10
    for line in got:
        assert line == json.loads(json.dumps(recorded[int(line["tick"])]))  # type: ignore[call-overload]
