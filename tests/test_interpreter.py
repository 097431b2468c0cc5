"""The tick loop: selection between SBMs, exploit/explore, stopping, drives."""

from __future__ import annotations

import pytest

from ethobt import Interpreter, load_task, run
from sims.kinematic import KinematicWorld
from tests.conftest import TASKS, make_task


@pytest.mark.parametrize("start", ["left", "right"])
def test_hand_coded_pbig_succeeds_from_both_starts(start: str) -> None:
    task = load_task(TASKS / "pbig.yaml").task
    result = run(task, KinematicWorld(), start=start)
    assert result.success and result.reason == "goal"
    assert result.steps < 150
    assert [s.ap for s in result.timeline] == ["move_to_box", "turn", "push"]


def _charging_percepts(battery: float) -> dict[str, float | bool]:
    world = KinematicWorld(start="left")
    p = dict(world.reset())
    p["battery.level"] = battery
    return p


def test_low_battery_selects_charging_and_a_full_one_pbig() -> None:
    interp = Interpreter(load_task(TASKS / "pbig_charging.yaml").task)
    names = [s.name for s in interp.sbms]
    assert names[interp.evaluate(_charging_percepts(0.3)).sbm] == "charging"
    assert names[interp.evaluate(_charging_percepts(1.0)).sbm] == "pbig"


def test_pbig_charging_recharges_then_completes_the_box_task() -> None:
    task = load_task(TASKS / "pbig_charging.yaml").task
    result = run(task, KinematicWorld(primitives=task.primitive_table()))
    assert result.success and result.reason == "goal"
    sbms = [s.sbm for s in result.timeline]
    first_charge = sbms.index("charging")
    assert "pbig" in sbms[:first_charge] and "pbig" in sbms[first_charge:]
    assert "charge" in [s.ap for s in result.timeline]
    assert result.final["battery.level"] > 0.5


def _forward_task(**sbm: object) -> object:
    return make_task(
        {"go": {"goal": "never", "dbms": [{"name": "go", "pf": "always", "ap": "noop"}], **sbm}},
        {"always": "1", "never": "0"},
        action_patterns={"noop": {"repeat": ["MOVE_F"]}},
    )


def test_leaving_the_arena_stops_the_run_as_a_failure() -> None:
    result = run(_forward_task(), KinematicWorld())  # type: ignore[arg-type]
    assert not result.success and result.reason == "out_of_arena"
    assert 35 < result.steps < 50  # about 1.75 m at 40 mm per primitive


def test_max_steps_bounds_the_run() -> None:
    result = run(_forward_task(), KinematicWorld(), max_steps=7)  # type: ignore[arg-type]
    assert (result.success, result.reason, result.steps) == (False, "max_steps", 7)


def test_no_active_dbm_and_nothing_to_explore_stops_with_a_message() -> None:
    task = make_task({"s": {"dbms": [{"name": "a", "pf": "off", "ap": "noop"}]}}, {"off": "0"})
    result = run(task, KinematicWorld())
    assert result.reason == "stopped" and result.steps == 0
    assert "no active DBM" in result.message and "'s'" in result.message


def test_explore_uses_the_learner_first_then_the_explore_ap() -> None:
    task = make_task(
        {"s": {"explore": "noop", "dbms": [{"name": "a", "pf": "off", "ap": "noop"}]}},
        {"off": "0"},
    )
    result = run(task, KinematicWorld(), max_steps=3)
    assert [(s.ap, s.mode) for s in result.timeline] == [("noop", "explore")]
    asked: list[str] = []

    def learner(sbm: str, percepts: object) -> str:
        asked.append(sbm)
        return "TURN_R"

    result = run(task, KinematicWorld(), max_steps=3, explorer=learner)
    assert asked == ["s", "s", "s"]
    assert [(s.ap, s.mode) for s in result.timeline] == [(None, "explore")]


def test_hull_drive_grows_and_a_consummatory_ap_reduces_it() -> None:
    task = make_task(
        {
            "eat": {"drives": ["hunger"], "dbms": [{"name": "eat", "pf": "hungry", "ap": "eat"}]},
            "idle": {"drives": ["calm"], "dbms": [{"name": "wait", "pf": "always", "ap": "noop"}]},
        },
        {"hungry": "1", "always": "1"},
        internal_states={
            "hunger": {"initial": 0.0, "growth": 0.1, "max": 1.0},
            "calm": {"value": 0.35},
        },
        action_patterns={
            "noop": {"repeat": ["TURN_L"]},
            "eat": {"repeat": ["TURN_R"], "reduces": {"hunger": 0.5}},
        },
    )
    result = run(task, KinematicWorld(), max_steps=12)
    # hunger 0, .1, .2, .3 (idle wins: 0.35 + 0.1 beats hunger + 0.1), then eat from 0.4 on,
    # which drops it by 0.5 - 0.1 per tick back below idle.
    assert [(s.sbm, s.end - s.start) for s in result.timeline][:3] == [
        ("idle", 4),
        ("eat", 1),
        ("idle", 4),
    ]


def test_policy_falls_back_to_default_then_to_explore() -> None:
    task = make_task(
        {"s": {"explore": "noop", "dbms": [{"name": "a", "pf": "always", "ap": "pol"}]}},
        {"always": "1"},
        state_encoders={"side": [{"name": "b", "value": "box.bearing", "bins": [0]}]},
        action_patterns={
            "noop": {"repeat": ["BACK"]},
            "pol": {"policy": {"state": "side", "table": {"1": "MOVE_F"}}},
        },
    )
    interp = Interpreter(task)
    ap = interp.patterns["pol"]
    assert ap.step({"box.bearing": 3.0}) == "MOVE_F"
    assert ap.step({"box.bearing": -3.0}) is None
    result = interp.run(KinematicWorld(start="left"), max_steps=1)  # box ahead-left: state 1
    assert [(s.ap, s.mode) for s in result.timeline] == [("pol", "exploit")]
