"""Remake the pictures of docs/monitor.md from ``tasks/pbig_charging.yaml --start low_battery``.

From that start the charging SBM wins first (find the dock, go to it, charge), then pbig
pushes the box to the goal. The script records the run's trace, draws ``ethobt plot`` and
``ethobt show-tree --at`` from it, and takes the live page (stepped to ``--live-tick``,
paused) and the replay (scrubbed to ``--replay-tick``) in headless system Chromium.

Run: ``python benchmarks/monitor_screenshots.py [--out docs/monitor]`` (needs ``chromium``
and ``playwright``, the ``[test]`` extra).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from playwright.sync_api import Page, sync_playwright  # noqa: E402

from ethobt.base.fileio import write_atomic  # noqa: E402
from tests.conftest import served  # noqa: E402

TASK = str(ROOT / "tasks" / "pbig_charging.yaml")
START = ("--start", "low_battery")


def ethobt(*args: str) -> None:
    """One ``ethobt`` command of this checkout; its failure ends the script."""
    subprocess.run([sys.executable, "-m", "cli", *args], cwd=ROOT, check=True)


def _at_tick(page: Page, tick: int) -> None:
    page.wait_for_function(f"() => document.body.dataset.tick === '{tick}'", timeout=10_000)
    page.wait_for_timeout(300)  # the canvases redraw on the next animation frames


def _shoot(page: Page, path: Path) -> None:
    write_atomic(path, page.screenshot(full_page=True))
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "monitor")
    parser.add_argument("--live-tick", type=int, default=20)
    parser.add_argument("--replay-tick", type=int, default=35)
    args = parser.parse_args()
    out = args.out.resolve()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    with tempfile.TemporaryDirectory() as scratch:
        trace = str(Path(scratch) / "t.jsonl")
        ethobt("run", TASK, *START, "--trace", trace, "--quiet")
        ethobt("plot", trace, "--out", str(out))
        ethobt("show-tree", TASK, "--at", trace, "--tick", str(args.live_tick), "--format", "png",
               "--out", str(out / "show_tree_pbig_charging.png"))
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1300, "height": 800})
            with served("run", TASK, *START, "--serve", "--paused") as url:
                page.goto(url)
                _at_tick(page, 0)
                for tick in range(1, args.live_tick + 1):
                    page.click("#step")
                    _at_tick(page, tick)
                _shoot(page, out / "live_pbig_charging.png")
            with served("replay", trace) as url:
                page.goto(url)
                page.wait_for_function("() => document.body.dataset.tick !== undefined")
                page.locator("#scrubber").fill(str(args.replay_tick))
                _at_tick(page, args.replay_tick)
                _shoot(page, out / "replay_pbig_charging.png")
            browser.close()


if __name__ == "__main__":
    main()
