"""The saved learner state (``TASK.ltm.json``) has the shape its typed dicts declare."""

from __future__ import annotations

import json

import pytest

from ethobt.dsl import registry
from ethobt.dsl.spec import LearningSpec
from ethobt.learning.ltm import LtmState
from ethobt.learning.tabular import LearnerState, make_learner


def _trained(method: str) -> LearnerState:
    learner = make_learner(method, ["left", "right"], LearningSpec(), seed=3)
    learner.step("s0", "left", "s1", None)
    learner.step("s1", "right", "GOAL", "goal")
    learner.end_episode(True)
    return learner.to_json()


@pytest.mark.parametrize("method", registry.learner_names(plugins=False))
def test_a_saved_learner_has_the_keys_its_typed_dict_declares(method: str) -> None:
    state = _trained(method)
    assert LearnerState.__required_keys__ <= set(state) <= set(LearnerState.__annotations__)
    if "ltm" in state:
        assert set(state["ltm"]) == set(LtmState.__annotations__)


@pytest.mark.parametrize("method", registry.learner_names(plugins=False))
def test_a_saved_learner_loads_back_to_the_same_state(method: str) -> None:
    state = json.loads(json.dumps(_trained(method)))
    again = make_learner(method, ["left", "right"], LearningSpec(), seed=3)
    again.load_json(state)
    assert again.to_json() == state
