"""The tick loop: selection between SBMs, exploit/explore, stopping, drives."""

from __future__ import annotations

import pytest

from ethobt import Interpreter, load_task, run
from ethobt.sims.kinematic import KinematicWorld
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


def test_pbig_charging_breaks_off_to_recharge_then_completes_the_box_task() -> None:
    task = load_task(TASKS / "pbig_charging.yaml").task
    # a hungrier battery than the file's, so that charging interrupts the box task
    world = KinematicWorld(primitives=task.primitive_table(), battery_drain=0.006)
    result = run(task, world, start="left")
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


def _policy_task(**policy: object) -> object:
    return make_task(
        {"s": {"explore": "noop", "dbms": [{"name": "a", "pf": "always", "ap": "pol"}]}},
        {"always": "1"},
        state_encoders={
            "side": [
                {"name": "b", "value": "box.bearing", "bins": [0]},
                {"name": "d", "value": "box.dist", "bins": [0.5, 1.0, 2.0]},
            ]
        },
        action_patterns={
            "noop": {"repeat": ["BACK"]},
            "pol": {"policy": {"state": "side", **policy}},
        },
    )


def test_policy_takes_the_nearest_learned_state_for_a_state_no_trial_visited() -> None:
    interp = Interpreter(_policy_task(table={"1,0": "MOVE_F", "0,3": "TURN_L"}))  # type: ignore[arg-type]
    ap = interp.patterns["pol"]
    assert ap.step({"box.bearing": 3.0, "box.dist": 0.1}) == "MOVE_F"  # in the table
    assert ap.step({"box.bearing": 3.0, "box.dist": 0.7}) == "MOVE_F"  # 1,1: one from 1,0
    assert ap.step({"box.bearing": -3.0, "box.dist": 1.5}) == "TURN_L"  # 0,2: one from 0,3
    result = interp.run(KinematicWorld(start="left"), max_steps=1)  # box ahead-left
    assert [(s.ap, s.mode) for s in result.timeline] == [("pol", "exploit")]


def test_policy_with_unseen_default_falls_back_to_default_then_to_explore() -> None:
    interp = Interpreter(_policy_task(table={"1,0": "MOVE_F"}, unseen="default"))  # type: ignore[arg-type]
    ap = interp.patterns["pol"]
    assert ap.step({"box.bearing": 3.0, "box.dist": 0.1}) == "MOVE_F"
    assert ap.step({"box.bearing": -3.0, "box.dist": 0.1}) is None  # no default: explore
    result = interp.run(KinematicWorld(start="right"), max_steps=1)  # box ahead-right
    assert [(s.ap, s.mode) for s in result.timeline] == [("noop", "explore")]
