"""benchmarks/turn_failures.py sorts a failed greedy turn run by how it ended."""

from __future__ import annotations

import subprocess
import sys

from benchmarks.turn_failures import failure
from tests.conftest import ROOT

TABLE = {"1,1,7,0": "MOVE_FR", "1,1,8,0": "BACK_L"}


def test_a_run_that_flips_across_one_bin_edge_is_a_2_cycle() -> None:
    states = ["1,1,7,0", "1,1,8,0", "1,1,8,0"] + ["1,1,7,0", "1,1,8,0"] * 5
    assert failure(states, TABLE, "max_steps") == "fail: 2-cycle"


def test_a_run_mostly_in_states_the_table_lacks_is_unseen() -> None:
    states = ["1,1,7,0", "2,1,4,0", "2,1,4,0", "2,1,4,0"]
    assert failure(states, TABLE, "max_steps") == "fail: unseen"


def test_any_other_failure_keeps_its_reason() -> None:
    states = ["1,1,7,0", "1,1,8,0", "1,2,9,0", "1,2,9,0"]
    assert failure(states, TABLE, "out_of_arena") == "fail: other (out_of_arena)"


def test_the_benchmark_prints_every_kind_with_its_interval() -> None:
    cmd = [sys.executable, str(ROOT / "benchmarks" / "turn_failures.py"), "--seeds", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "sprl, seeds 0–0 x 2 starts:" in done.stdout
    assert done.stdout.count("/2 = ") == len(done.stdout.splitlines()) - 1
