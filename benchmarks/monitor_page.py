"""How responsive the monitor page is on a 4,000-DBM task (issue 14), in headless Chromium.

Serves ``benchmarks/monitor_overhead.py --serve`` (a live 4,000-DBM random in-tree), opens the
page with playwright on the system Chromium, pauses the run and times: one tree redraw as it
starts (collapsed near the goal), *Expand all* (server relayout and redraw), a redraw with all
4,000 nodes in view, and a search. Also the Python layout of a 4,000-node chain and tree.

Run: ``python benchmarks/monitor_page.py`` (needs ``chromium`` and ``playwright``).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from playwright.sync_api import sync_playwright  # noqa: E402

from benchmarks.synthetic import generate  # noqa: E402
from ethobt.views.layout import tree_positions  # noqa: E402

DRAW = """() => { const t0 = performance.now();
  for (let k = 0; k < 10; k++) drawTree(); return (performance.now() - t0) / 10; }"""


def main() -> None:
    for kind in ("chain", "tree"):
        children = generate(1, 4000, kind).children[0]
        start = time.perf_counter()
        tree_positions(children)
        print(f"layout of a 4,000-node {kind}: {(time.perf_counter() - start) * 1e3:.1f} ms")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    script = [sys.executable, str(ROOT / "benchmarks" / "monitor_overhead.py")]
    server = subprocess.Popen(
        [*script, "--serve", "0", "--speed", "4"], stderr=subprocess.PIPE, text=True
    )
    try:
        assert server.stderr is not None
        url = next(ln.split()[1] for ln in server.stderr if ln.startswith("monitor: "))
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1400, "height": 860})
            page.goto(url)
            page.wait_for_function("() => document.body.dataset.tick !== undefined")
            page.click("#pause")
            print(f"redraw, started collapsed: {page.evaluate(DRAW):.1f} ms")
            start = time.perf_counter()
            page.click("#expand")
            page.wait_for_function(
                "() => window.ethobtMonitor.sbms[0].hidden.every((h) => h === 0)"
            )
            took = (time.perf_counter() - start) * 1e3
            print(f"expand all (server relayout + redraw): {took:.0f} ms")
            page.click("#fit")
            print(f"redraw, all 4,000 nodes in view: {page.evaluate(DRAW):.1f} ms")
            start = time.perf_counter()
            page.fill("#search", "d3999")
            page.wait_for_function(
                "() => document.getElementById('search-count').textContent === '1 match'"
            )
            print(f"search over 4,000 names: {(time.perf_counter() - start) * 1e3:.0f} ms")
            browser.close()
    finally:
        server.terminate()
        server.wait()


if __name__ == "__main__":
    main()
