"""DBM-sequence learning (Sec. 5.5) on the kinematic pbig_charging setup, then `ethobt run`."""

from __future__ import annotations

import shutil
from pathlib import Path

from typer.testing import CliRunner

from cli import app
from ethobt.dsl.loading import load_task
from ethobt.dsl.world import Primitive
from ethobt.learning import learn_sbm, save
from ethobt.sims.kinematic import KinematicWorld
from tests.conftest import TASKS


def learn(path: Path, sbm: str) -> list[bool]:
    loaded = load_task(path)
    prims = {n: Primitive(p.forward, p.turn) for n, p in loaded.task.primitives.items()}
    run = learn_sbm(loaded, KinematicWorld(prims, seed=0), sbm, episodes=10, seed=0)
    save(loaded, run)
    return [e.success for e in run.episodes]


def test_learned_dbms_reach_the_goal_and_the_file_then_runs(tmp_path: Path) -> None:
    path = tmp_path / "pbig_charging_learn.yaml"
    shutil.copy(TASKS / "pbig_charging_learn.yaml", path)
    pbig = learn(path, "pbig")
    assert all(pbig[-3:]), pbig
    charging = learn(path, "charging")
    assert all(charging[-3:]), charging
    task = load_task(path).task
    for sbm in ("pbig", "charging"):
        dbms = task.sbms[sbm].dbms
        assert dbms and all(d.learned and d.learned.reliability > 0.8 for d in dbms)
        assert [d.next for d in dbms].count(None) == 1  # one goal leaf: an in-tree
    assert {d.ap for d in task.sbms["charging"].dbms} == {"look_for_dock", "go_to_dock", "charge"}
    for start in ("left", "right"):
        result = CliRunner().invoke(app, ["run", str(path), "--start", start, "--quiet"])
        assert result.exit_code == 0, (start, result.output)
        assert result.output.startswith("success")


def test_in_the_papers_setting_pbig_is_learned_while_charging_competes(tmp_path: Path) -> None:
    path = tmp_path / "pbig_charging_learn.yaml"
    shutil.copy(TASKS / "pbig_charging_learn.yaml", path)
    for sbm, compete in (("charging", False), ("pbig", True)):
        loaded = load_task(path)
        prims = loaded.task.primitive_table()
        run = learn_sbm(loaded, KinematicWorld(prims), sbm, seed=3, compete=compete)
        assert run.verified, run.why_not
        assert run.check is not None and run.check.complete
        assert len(run.episodes) < loaded.task.learning.episodes  # stopped by the rule
        save(loaded, run)
    for start in ("left", "right", "low_battery", "docked"):
        result = CliRunner().invoke(app, ["run", str(path), "--start", start, "--quiet"])
        assert result.exit_code == 0, (start, result.output)
