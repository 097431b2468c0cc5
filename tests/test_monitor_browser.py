"""The monitor page in a real headless browser: the system Chromium, driven by playwright.

Skipped only when no Chromium binary is installed (``.ci/run`` installs one with apt-get);
the browser is the system's (``executable_path``), never one that playwright downloads.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from ethobt.traces.reader import read_trace
from tests.conftest import TASKS, served

CHROMIUM = os.environ.get("ETHOBT_CHROMIUM") or next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium binary (apt-get install chromium; .ci/run does)"
)
ORANGE = (232, 89, 12)  # the selection colour of monitor.js


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    page = browser.new_page(viewport={"width": 1300, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # the page runs under its Content-Security-Policy: a violation is a console error
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    yield page
    page.close()
    assert errors == []


def _open(page: Any, url: str) -> None:
    page.goto(url)
    page.wait_for_function("() => document.body.dataset.tick !== undefined", timeout=10_000)


def _wait_tick(page: Any, tick: int) -> None:
    page.wait_for_function(f"() => document.body.dataset.tick === '{tick}'", timeout=10_000)


def _selected_node_border(page: Any) -> tuple[int, int, int]:
    """The colour of the tree canvas at the left border of the selected DBM's box."""
    return tuple(
        page.evaluate(
            """async () => {
              // the canvas is redrawn on the next animation frame after a tick arrives
              await new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok)));
              const S = window.ethobtMonitor, sel = S.cur.selected;
              const s = S.sbms.find((x) => x.name === sel.sbm), i = s.dbms.indexOf(sel.dbm);
              const c = document.getElementById('tree'), dpr = window.devicePixelRatio || 1;
              const x = (20 + s.x[i] * 170) * S.view.s + S.view.ox;
              const y = ((s.y0 + 1 + s.y[i]) * 44 + 16) * S.view.s + S.view.oy;
              const g = c.getContext('2d');
              const px = g.getImageData(Math.round(x * dpr), Math.round(y * dpr), 1, 1).data;
              return [px[0], px[1], px[2]];
            }"""
        )
    )


def test_live_page_shows_the_tree_and_highlights_the_selected_dbm(page: Any) -> None:
    with served("run", str(TASKS / "pbig_charging.yaml"), "--serve", "--paused") as url:
        _open(page, url)
        page.wait_for_timeout(300)  # one animation frame draws the tree
        drawn = set(page.evaluate("window.ethobtMonitor.drawn"))
        assert drawn >= {
            "search",
            "move_to_box",
            "turn",
            "push",
            "find_dock",
            "go_to_dock",
            "charge",
        }
        selected = page.evaluate("window.ethobtMonitor.cur.selected")
        assert (selected["sbm"], selected["dbm"]) == ("pbig", "move_to_box")
        assert page.locator("#dbm-bars .row.selected").get_attribute("data-dbm") == "move_to_box"
        assert page.locator("#sbm-bars .row.selected").get_attribute("data-sbm") == "pbig"
        assert _selected_node_border(page) == ORANGE
        assert "move_to_box" in page.locator("#selection").inner_text()


def test_live_bars_change_between_ticks_when_stepping(page: Any, tmp_path: Path) -> None:
    task = tmp_path / "growing.yaml"
    task.write_text(
        "ethobt: 1\nname: growing\n"
        "perception: {always: '1'}\n"
        "internal_states: {urge: {initial: 0.1, growth: 0.05}}\n"
        "action_patterns: {spin: {repeat: [TURN_L]}}\n"
        "sbms: {s: {drives: [urge], dbms: [{name: spin, pf: always, ap: spin}]}}\n",
        encoding="utf-8",
    )
    with served("run", str(task), "--serve", "--paused", "--max-steps", "50") as url:
        _open(page, url)
        before = page.locator("#sbm-bars .row .num").inner_text()
        width = page.locator("#sbm-bars .bar.drives").get_attribute("style")
        page.click("#step")
        _wait_tick(page, 1)
        page.click("#step")
        _wait_tick(page, 2)
        after = page.locator("#sbm-bars .row .num").inner_text()
        assert (float(before), float(after)) == pytest.approx((0.1 + 0.1, 0.2 + 0.1))
        assert page.locator("#sbm-bars .bar.drives").get_attribute("style") != width
        page.click("#pause")  # resume: the run goes on and ends
        page.wait_for_function(
            "() => document.getElementById('verdict').textContent.includes('failure')",
            timeout=15_000,
        )


def test_replay_scrubber_moves_to_a_given_tick_and_jumps_to_switches(
    page: Any, tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from cli import app

    path = tmp_path / "t.jsonl"
    # from low_battery it charges first, then pushes: an SBM switch after tick 40
    args = [
        "run",
        str(TASKS / "pbig_charging.yaml"),
        "--start",
        "low_battery",
        "--trace",
        str(path),
    ]
    assert CliRunner().invoke(app, args).exit_code == 0
    trace = read_trace(path)
    with served("replay", str(path)) as url:
        _open(page, url)
        page.locator("#scrubber").fill("40")
        _wait_tick(page, 40)
        assert page.locator("#tick").inner_text() == "40"
        want = trace.ticks[40]["selected"]["dbm"]
        assert page.locator("#dbm-bars .row.selected").get_attribute("data-dbm") == want
        page.click("[data-jump=sbm]")
        next_sbm = next(s["tick"] for s in trace.switches() if s["tick"] > 40
                        and s["sbm"] != trace.ticks[40]["selected"]["sbm"])  # fmt: skip
        _wait_tick(page, next_sbm)
        assert page.locator("#scrubber").input_value() == str(next_sbm)
        assert _selected_node_border(page) == ORANGE
