"""The monitor without a browser: run control, the live observer, the HTTP routes."""

from __future__ import annotations

import json
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from pathlib import Path

import pytest

from ethobt import Interpreter, load_task
from ethobt.monitor.live import LiveMonitor, RunControl, Snapshotter
from ethobt.sims.kinematic import KinematicWorld
from ethobt.traces.writer import TraceSource
from ethobt.views.layout import selected_path, tree_positions
from tests.conftest import ROOT, TASKS, served


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


def _post(url: str, body: dict) -> dict:
    """A state change as a script makes it: JSON, with the session's token (docs/monitor.md)."""
    root = url[: url.index("/api/")]
    with urllib.request.urlopen(root + "/api/token", timeout=10) as r:
        token = r.read().decode()
    headers = {"Content-Type": "application/json", "X-Ethobt-Token": token}
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers=headers)
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _until(condition: Callable[[], bool], timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def test_in_tree_layout_puts_the_goal_right_and_parents_around_their_child() -> None:
    x, y = tree_positions([2, 2, 3, None])  # a and b feed c, c feeds the goal d
    assert x == [0.0, 0.0, 1.0, 2.0]
    assert y == [0.0, 1.0, 0.5, 0.5]
    assert selected_path([2, 2, 3, -1], 1) == [1, 2, 3] and selected_path([-1], None) == []


def test_a_4000_deep_chain_lays_out_without_recursion() -> None:
    x, y = tree_positions([*range(1, 4000), None])
    assert x[0] == 0.0 and x[-1] == 3999.0 and set(y) == {0.0}


def test_paused_loop_runs_exactly_one_tick_per_step() -> None:
    loaded = load_task(TASKS / "pbig.yaml")
    control = RunControl(paused=True)
    monitor = LiveMonitor(TraceSource(), control)
    run = threading.Thread(
        target=lambda: Interpreter(loaded.task).run(KinematicWorld(), observers=[monitor]),
        daemon=True,
    )
    run.start()
    _until(lambda: monitor.record is not None)
    time.sleep(0.1)
    assert monitor.record is not None and monitor.record.tick == 0  # held at the first tick
    for expected in (1, 2, 3):
        control.command("step")
        _until(lambda n=expected: monitor.record is not None and monitor.record.tick >= n)
        time.sleep(0.05)
        assert monitor.record.tick == expected  # and no further
    control.command("resume")
    run.join(5)
    assert monitor.result is not None and monitor.result["success"]
    assert [s["ap"] for s in monitor.switches] == ["move_to_box", "turn", "push"]
    assert len(monitor.path) == monitor.result["steps"]


def test_speed_limit_paces_the_loop() -> None:
    control = RunControl(speed=50.0)
    start = time.perf_counter()
    for _ in range(6):
        control.wait_turn()
    assert time.perf_counter() - start >= 5 / 50.0 * 0.9


def test_snapshots_are_rate_limited_and_skip_unchanged_ticks() -> None:
    loaded = load_task(TASKS / "pbig.yaml")
    monitor = LiveMonitor(TraceSource(), RunControl())
    Interpreter(loaded.task).run(KinematicWorld(), max_steps=3, observers=[monitor])
    snap = Snapshotter(monitor, rate=1.0)
    line = snap.poll()
    assert line is not None and json.loads(line)["tick"] == 2
    assert snap.poll() is None and snap.poll(force=True) is None  # nothing new


def test_unknown_control_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown control"):
        RunControl().command("rewind")


def test_replay_routes_serve_header_layout_and_ticks(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from cli import app

    trace = tmp_path / "t.jsonl"
    assert (
        CliRunner().invoke(app, ["run", str(TASKS / "pbig.yaml"), "--trace", str(trace)]).exit_code
        == 0
    )
    with served("replay", str(trace)) as url:
        info = _get(url + "api/info")
        assert info["mode"] == "replay" and info["ticks"] > 50
        assert info["layout"][0]["dbms"] == ["search", "move_to_box", "turn", "push"]
        assert _get(url + "api/tick/7")["tick"] == 7
        with pytest.raises(urllib.error.HTTPError):
            _get(url + "api/tick/100000")
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "/static/monitor.js" in page and "http" not in page.replace("http-equiv", "")


def test_live_routes_step_a_paused_run_and_stream_its_ticks() -> None:
    with served("run", str(TASKS / "pbig.yaml"), "--serve", "--paused") as url:
        info = _get(url + "api/info")
        assert info["mode"] == "live" and info["status"]["paused"]
        status = _post(url + "api/control", {"action": "step"})
        assert status["paused"]
        _until(lambda: _get(url + "api/info")["status"]["tick"] == 1)
        with urllib.request.urlopen(url + "api/events", timeout=10) as stream:
            first = json.loads(stream.readline().decode().removeprefix("data: "))
        assert first["tick"]["tick"] == 1 and first["switches"][0]["dbm"] == "move_to_box"
        with pytest.raises(urllib.error.HTTPError, match="400"):
            _post(url + "api/control", {"action": "x"})


def test_page_assets_ship_in_the_package() -> None:
    static = ROOT / "ethobt" / "monitor" / "static"
    assert {p.name for p in static.iterdir()} >= {"index.html", "monitor.js", "monitor.css"}
    text = "".join(p.read_text() for p in static.iterdir())
    assert "cdn" not in text.lower() and "https://" not in text
