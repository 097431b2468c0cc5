"""The learning benchmarks take a slice (--first-seed, --seeds, an AP or SBM filter) and write
one JSON record per run (--json), so that a reviewer can rerun a part of a table."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from benchmarks.slices import FIELDS
from tests.conftest import ROOT


def bench(name: str, tmp_path: Path, *args: str) -> tuple[str, list[dict[str, Any]]]:
    out = tmp_path / "records.json"
    cmd = [sys.executable, str(ROOT / "benchmarks" / name), *args, "--backend", "inline"]
    cmd += ["--store", str(tmp_path / "store"), "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout, json.loads(out.read_text())["records"]


def test_asm_tables_runs_one_ap_one_method_for_a_seed_slice(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    args = ("--first-seed", "5", "--seeds", "1", "--ap", "move_to_box", "--protocol", "paper")
    out, records = bench("asm_tables.py", tmp_path, *args, "--method", "q", "--out", str(page))
    assert not page.exists()  # a filtered run prints its tables, writes no page
    assert "seeds 5–5" in out and "| move-to-box | successful runs only |" in out
    assert "| turn |" not in out and "Table 4" not in out
    assert [(r["method"], r["ap"], r["start"]) for r in records] == [
        ("hand", "all", "left"),
        ("hand", "all", "right"),
        ("q", "move_to_box", "left"),
        ("q", "move_to_box", "right"),
    ]
    for r in records:
        assert list(r)[: len(FIELDS)] == list(FIELDS) and r["seed"] == 5
    learned = records[2:]
    assert all(r["trials"] == 10 and 0 <= r["successes"] <= 10 for r in learned)
    assert all(r["primitives"] > 0 and isinstance(r["succeeded"], bool) for r in records)


def test_learn_reliability_learns_only_the_sbm_asked_for(tmp_path: Path) -> None:
    args = ("--first-seed", "2", "--seeds", "1", "--sbm", "charging")
    out, records = bench("learn_reliability.py", tmp_path, *args)
    assert "seeds 2–2 (1-3)" in out and "charging learned" in out and "3." not in out
    calls = [r for r in records if r["sbm"] is not None]
    assert [(r["part"], r["sbm"], r["seed"]) for r in calls] == [("1", "charging", 2)] + [
        ("2", "charging", 2)
    ]
    # part 1: charging alone reaches no goal of the task, so it does not help and is not
    # written; part 2 (the paper's order) writes it with --force
    assert [r["written"] for r in calls] == [False, True]
    runs = [r for r in records if r["sbm"] is None]
    assert len(runs) == 8 and {r["start"] for r in runs} == {
        "left",
        "right",
        "low_battery",
        "docked",
    }


def test_batch_bound_splits_one_at_a_time_time_into_shared_and_per_agent_parts(
    tmp_path: Path,
) -> None:
    args = ["--first-seed", "0", "--seeds", "1", "--ap", "move_to_box", "--protocol", "paper"]
    args += ["--method", "sprl", "--backend", "inline", "--one-at-a-time"]
    args += ["--out", str(tmp_path / "page.md"), "--store", str(tmp_path / "store")]
    cmd = [sys.executable, str(ROOT / "benchmarks" / "batch_bound.py"), *args]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    shared, agent = (
        float(re.search(rf"^{part}: [\d.]+ s = ([\d.]+) %$", out, re.M)[1])  # type: ignore[index]
        for part in ("can be batched", "per agent")
    )
    assert shared + agent == pytest.approx(100, abs=0.2)  # the two parts are the whole run
    assert float(re.search(r"^ +world +[\d.]+ s +([\d.]+) %$", out, re.M)[1]) > 0  # type: ignore[index]
    bound = float(out.splitlines()[-1].split(": ")[-1])
    assert bound == pytest.approx(100 / agent, rel=0.02) and bound > 1  # from the rounded share
