"""The monitor page in a real headless browser: the system Chromium, driven by playwright.

Skipped only when no Chromium binary is installed (``.ci/run`` installs one with apt-get);
the browser is the system's (``executable_path``), never one that playwright downloads.
"""

from __future__ import annotations

import http.server
import json
import os
import re
import shutil
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from ethobt.traces.reader import read_trace
from tests.conftest import TASKS, served
from tests.monitor_client import Served, call, get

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
        # evil.test: a host name that rebinds to the monitor's address (DNS rebinding)
        rules = "--host-resolver-rules=MAP evil.test 127.0.0.1"
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", rules])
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


# ---------------------------------------------------------------- issue 24.1 and 25.7

MARKUP = '<img src=x onerror="window.pwned=(window.pwned||0)+1">'
ATTACK = """<!doctype html><title>elsewhere</title>
<form id=f target=sink method=POST enctype=text/plain action="{m}/api/control">
<input name='{{"action": "step", "x": "' value='"}}'></form><iframe name=sink></iframe>
<script>
const M = "{m}", body = JSON.stringify({{action: "step"}});
const post = (path, mode, type, data) => fetch(M + path,
  {{method: "POST", mode, headers: type ? {{"Content-Type": type}} : {{}}, body: data}});
const tries = [
  post("/api/control", "no-cors", "text/plain", body),
  post("/api/control", "no-cors", "", body),
  post("/api/control", "cors", "application/json", body),
  post("/api/layout", "cors", "application/json", "{{}}"),
  fetch(M + "/api/token").then((r) => r.text()),
  fetch(M + "/api/info").then((r) => r.text()),
];
document.getElementById("f").submit();
Promise.allSettled(tries).then((rs) => {{
  const what = (v) => (typeof v === "string" ? "read" : v.type);
  window.outcome = rs.map((r) => (r.status === "fulfilled" ? what(r.value) : "refused"));
}});
</script>"""


@contextmanager
def _elsewhere(html: str) -> Iterator[str]:
    """Another origin (another port of 127.0.0.1) serving one page."""

    class One(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(html.encode())

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), One)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)


def test_a_cross_origin_page_fails_to_change_or_read_the_run(browser: Any) -> None:
    with Served("run", str(TASKS / "pbig.yaml"), "--serve", "--paused") as s:
        before = get(s, "/api/info")["status"]
        page = browser.new_page()
        with _elsewhere(ATTACK.format(m=s.url.rstrip("/"))) as there:
            page.goto(there)
            page.wait_for_function("() => window.outcome !== undefined", timeout=10_000)
            page.wait_for_timeout(300)  # the form's request too
            outcome = page.evaluate("window.outcome")
        page.close()
        # the no-cors posts reach the server (which refuses them; CORP hides even the refusal)
        assert "read" not in outcome and outcome[2:] == ["refused"] * 4, outcome
        assert get(s, "/api/info")["status"] == before  # not stepped, not resumed


def test_a_rebound_host_name_gets_no_data(browser: Any) -> None:
    with Served("run", str(TASKS / "pbig.yaml"), "--serve", "--paused") as s:
        page = browser.new_page()
        for path in ("", "api/info", "api/token"):  # evil.test resolves to 127.0.0.1 here
            reply = page.goto(f"http://evil.test:{s.port}/{path}")
            assert reply is not None and reply.status == 400
            assert "pbig" not in page.content() and s.token not in page.content()
        page.close()


def _xss_trace(tmp_path: Path) -> Path:
    """pbig's trace with markup where a trace holds strings and numbers."""
    from typer.testing import CliRunner

    from cli import app

    path = tmp_path / "t.jsonl"
    assert (
        CliRunner().invoke(app, ["run", str(TASKS / "pbig.yaml"), "--trace", str(path)]).exit_code
        == 0
    )
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    lines[0]["task"] = MARKUP
    for line in lines[1:]:
        if "dbms" in line:
            line["dbms"]["pbig"]["STEP"][0] = MARKUP
            line["dbms"]["pbig"]["released"][1] = "<script>window.pwned=1</script>"
            line["selected"]["reason"] = MARKUP
    path.write_text("".join(json.dumps(line) + "\n" for line in lines))
    return path


def test_an_xss_trace_is_rendered_as_text(browser: Any, tmp_path: Path) -> None:
    trace = _xss_trace(tmp_path)
    served = Served("replay", str(trace))
    try:
        served.__enter__()
    except AssertionError:  # a reader that refuses the trace outright is safe too
        status, _, err = served.stop()
        assert status == 2 and "Traceback" not in err
        return
    try:
        raw = call(served, "GET", "/")[1].decode()
        assert MARKUP not in raw and "&lt;img src=x" in raw  # the server's tick, escaped
        context = browser.new_context(bypass_csp=True)  # the escaping alone, without the CSP
        page = context.new_page()
        _open(page, served.url)
        page.evaluate("() => inspect({sbm: 'pbig', node: 0})")  # the details box shows STEP
        page.locator("#scrubber").fill("3")
        _wait_tick(page, 3)
        page.wait_for_timeout(200)
        assert page.evaluate("window.pwned") is None
        assert page.locator("img").count() == 0 and page.locator("main script").count() == 0
        assert MARKUP in page.locator("#values").text_content()
        assert MARKUP in page.locator("#details").text_content()
        assert MARKUP in page.locator("#title").text_content()
        context.close()
    finally:
        served.stop()


def _cells(page_text: str, sbm: str, line: dict[str, Any], header: dict[str, Any]) -> None:
    """Every DBM of ``sbm`` has its row with the tick's V, V̂, STEP and released."""
    cols = line["dbms"][sbm]
    for i, name in enumerate(header["sbms"][sbm]["dbms"]):
        v, hat, step, rel = (cols[k][i] for k in ("V", "V_hat", "STEP", "released"))
        want = f"{name} {v:.3f} {hat:.3f} {step} {rel}"
        assert want in page_text, want


def test_dump_dom_shows_the_selected_path_and_every_sbm_and_dbm_value() -> None:
    with Served("run", str(TASKS / "pbig_charging.yaml"), "--serve", "--paused") as s:
        line, header = get(s, "/api/tick/latest"), get(s, "/api/info")["header"]
        for _ in range(3):  # once in CI a dump came before the tables were filled (open)
            done = subprocess.run(
                [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", s.url],
                capture_output=True, text=True, timeout=120,
            )  # fmt: skip
            dom = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", done.stdout))
            if " tick - " not in dom:
                break
    assert "SBM pbig, DBM move_to_box (path to the goal: move_to_box → turn → push)" in dom
    for sbm, terms in line["sbms"].items():  # type: ignore[union-attr]
        assert f"{sbm} {terms['V']:.3f} {terms['drives']:.3f}" in dom
        _cells(dom, sbm, line, header)  # type: ignore[arg-type]


def test_the_tables_follow_the_run_when_stepping(page: Any) -> None:
    with Served("run", str(TASKS / "pbig_charging.yaml"), "--serve", "--paused") as s:
        _open(page, s.url)
        for tick in (1, 2):
            page.click("#step")
            _wait_tick(page, tick)
        line, header = get(s, "/api/tick/latest"), get(s, "/api/info")["header"]
        text = re.sub(
            r"\s+", " ", page.locator("#values").evaluate("(e) => e.innerText.replace(/\\t/g, ' ')")
        )
        assert text.startswith(f"Selected path tick 2: SBM {line['selected']['sbm']}")  # type: ignore[index]
        for sbm in line["sbms"]:  # type: ignore[union-attr]
            _cells(text, sbm, line, header)  # type: ignore[arg-type]
        page.click("#tables")  # shown on screen as well
        assert page.locator("#values").bounding_box()["width"] > 100


def test_ctrl_c_with_a_page_open_is_clean(page: Any) -> None:
    with Served("run", str(TASKS / "pbig_charging.yaml"), "--serve", "--speed", "2") as s:
        _open(page, s.url)
        closed = s.port_closed_after()
        status, _, err = s.stop()
    assert status == 130 and err.rstrip().endswith("interrupted")
    assert "Traceback" not in err and "Cancel" not in err and closed < 2.0, (closed, err)
