"""One learning episode over a World, for an action pattern (Sec. 5.4) or a DBM sequence (5.5).

Both loops sit on the interpreter's compiled signals and patterns and on the World protocol;
the learner (SPRL, Q-learning or Dyna-Q) picks every action. An episode ends at its goal
(success), when the robot leaves the arena or at the time bound (failure; SPRL then leaves its
model untouched).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ethobt.interpreter import Interpreter
from ethobt.learning.ltm import GOAL
from ethobt.learning.states import PatternStates
from ethobt.learning.tabular import Learner, Outcome
from ethobt.motivation import select_dbm
from ethobt.patterns import StateEncoder
from ethobt.world import Percepts, World


@dataclass
class Episode:
    success: bool
    reason: str  # goal | out_of_arena | time_bound | lead_in
    steps: int  # primitives chosen by the learner (AP) or action patterns run (DBM sequence)
    primitives: int  # every primitive of the episode, lead-in included
    seconds: float


def _active(interp: Interpreter, percepts: Percepts, signals: list[int]) -> bool:
    return any(interp.signals[i](percepts) > 0.0 for i in signals)


def lead_in(
    interp: Interpreter, world: World, percepts: Percepts, sbm: str, dbm: str, limit: int
) -> tuple[Percepts, int] | None:
    """Run the task's own APs until ``dbm`` is the selected DBM of ``sbm`` (eq. (4)).

    This is where a turn or push episode starts: where the preceding action patterns leave
    the robot. None if the robot leaves the arena, cannot act or ``limit`` runs out first.
    """
    k = [s.name for s in interp.sbms].index(sbm)
    compiled = interp.sbms[k]
    target = compiled.dbm_names.index(dbm)
    active: str | None = None
    for steps in range(limit):
        if percepts.get("out_of_arena", False):
            return None
        chosen = select_dbm(compiled.graph, interp.evaluate(percepts).dbm_values[k])
        if chosen == target:
            return percepts, steps
        name = compiled.explore if chosen is None else compiled.dbm_aps[chosen]
        if name is None:
            return None
        pattern = interp.patterns[name]
        if name != active:
            pattern.reset()
            active = name
        action = pattern.step(percepts)
        if not isinstance(action, str):
            return None
        percepts = world.act(action)
    return None


def run_ap_episode(
    interp: Interpreter,
    world: World,
    learner: Learner,
    *,
    sbm: str,
    dbm: str,
    encoder: StateEncoder,
    subgoal: list[int],
    seed: int,
    start: str | None,
    max_steps: int,
    hold: int = 1,
) -> Episode:
    """Learn the AP of ``dbm`` for one episode: lead in, then primitives until the subgoal."""
    clock = time.perf_counter()
    started = lead_in(interp, world, world.reset(seed=seed, start=start), sbm, dbm, max_steps)
    if started is None:
        learner.end_episode(False)
        return Episode(False, "lead_in", 0, max_steps, time.perf_counter() - clock)
    percepts, before = started
    reason, steps = "time_bound", 0
    if _active(interp, percepts, subgoal):
        reason = "goal"
    state = encoder.encode(percepts)
    outcome: Outcome
    while reason == "time_bound" and steps < max_steps:
        action = learner.act(state)
        for _ in range(min(hold, max_steps - steps)):
            percepts = world.act(action)
            steps += 1
            outcome = None
            if _active(interp, percepts, subgoal):
                outcome, reason = "goal", "goal"
            elif percepts.get("out_of_arena", False):
                outcome, reason = "fail", "out_of_arena"
            following = GOAL if outcome == "goal" else encoder.encode(percepts)
            if outcome is not None or following != state:
                break
        learner.step(state, action, following, outcome)
        state = following
    learner.end_episode(reason == "goal")
    return Episode(reason == "goal", reason, steps, before + steps, time.perf_counter() - clock)


def run_dbm_episode(
    interp: Interpreter,
    world: World,
    learner: Learner,
    *,
    pfs: list[str],
    goal: str,
    seed: int,
    start: str | None,
    max_steps: int,
    ap_max_steps: int,
) -> Episode:
    """Learn a DBM sequence for one episode (Sec. 5.5).

    The state is the pattern of active candidate PFs; an action is an action pattern, run
    until the state changes, the goal PF becomes active or ``ap_max_steps`` primitives pass.
    ``max_steps`` bounds the primitives of the whole episode.
    """
    clock = time.perf_counter()
    states = PatternStates(interp, pfs)
    goal_pf = interp.signals[interp.signal_index[goal]]
    percepts = world.reset(seed=seed, start=start)
    reason, steps, primitives = "time_bound", 0, 0
    if goal_pf(percepts) > 0.0:
        reason = "goal"
    state = states.encode(percepts)
    outcome: Outcome
    while reason == "time_bound" and primitives < max_steps:
        name = learner.act(state)
        pattern = interp.patterns[name]
        pattern.reset()
        steps += 1
        following = state
        outcome = None
        for _ in range(min(ap_max_steps, max_steps - primitives)):
            action = pattern.step(percepts)
            if not isinstance(action, str):
                break
            percepts = world.act(action)
            primitives += 1
            if goal_pf(percepts) > 0.0:
                outcome, reason = "goal", "goal"
                break
            if percepts.get("out_of_arena", False):
                outcome, reason = "fail", "out_of_arena"
                break
            following = states.encode(percepts)
            if following != state:
                break
        learner.step(state, name, GOAL if outcome == "goal" else following, outcome)
        state = following
    learner.end_episode(reason == "goal")
    return Episode(reason == "goal", reason, steps, primitives, time.perf_counter() - clock)
