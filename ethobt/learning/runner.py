"""Learning runs behind ``ethobt learn``: episodes up to a stopping rule, checks, edits.

``learn_ap`` learns one action pattern from scratch over the task's primitives (Sec. 5.4 of
the ASM paper) and yields a policy table; ``learn_sbm`` learns the DBM sequence of an SBM that
has action patterns but no DBMs (Sec. 5.5) and yields Fig. 8 nodes.

``episodes`` is a budget. After every successful episode whose greedy result (the policy
table, or the Fig. 8 in-tree) differs from the last one checked, that result is run greedily
from every start of the world over ``learning.check_seeds`` world seeds; learning stops as soon
as it reaches its goal in all of those runs. If the budget runs out first, the best result
checked is kept (docs/learning.md, "Stopping rule"). The learner's state (Q table, LTM, Dyna
model) is kept in ``TASK.ltm.json`` beside the task (:mod:`ethobt.learning.saved`), so that
``--resume`` continues; what a run yields, and how it compares with the file, is
:mod:`ethobt.learning.results`.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

from ethobt.base.errors import InvalidInput
from ethobt.dsl import registry
from ethobt.dsl.loading import LoadedTask
from ethobt.dsl.spec import SbmSpec, Task
from ethobt.dsl.world import World
from ethobt.dsl.yamlio.edit import Edit, apply_edits
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.kinds.policy import PolicyAP
from ethobt.learning.episodes import (
    Episode,
    PolicyTrial,
    SequenceExplorer,
    run_ap_episode,
    run_dbm_episode,
)
from ethobt.learning.insert import LearnedNode, grow_in_tree
from ethobt.learning.ltm import GOAL
from ethobt.learning.results import LearnRun, load_text
from ethobt.learning.saved import ltm_path, read_state
from ethobt.learning.sprl import Sprl
from ethobt.learning.states import NO_PF, subgoal
from ethobt.learning.tabular import Learner, make_learner
from ethobt.learning.verify import Verification, check_seeds, verify, world_starts
from ethobt.learning.writeback import dbm_edits, policy_edit

METHODS = tuple(registry.learner_names())  # the registered learning methods, not loaded
OnEpisode = Callable[[int, Episode], None]
Result = TypeVar("Result")




@dataclass(frozen=True)
class Protocol:
    """When learning stops: at the stopping rule (the default), or after a fixed number of
    episodes or of successful ones, as the paper's experiments count them (Sec. 5.4)."""

    rule: bool = True
    successes: int | None = None


@dataclass
class _Checked(Generic[Result]):
    result: Result
    check: Verification


def _learn_until_verified(
    learner: Learner,
    budget: int,
    starts: Sequence[str],
    seed: int,
    episode: Callable[[int, str], Episode],
    candidate: Callable[[], tuple[Hashable, Result] | None],
    check: Callable[[Result], Verification],
    on_episode: OnEpisode | None,
    protocol: Protocol,
) -> tuple[list[Episode], _Checked[Result] | None, bool]:
    """Episodes until the stopping rule holds or ``budget`` is spent; returns them, the best
    checked result, and whether it met the rule.

    Episode k has world seed ``seed * 1000 + k`` (k counts the learner's episodes) and its start
    in turn from ``starts``, or, once a check failed, from the starts that check failed from.
    The paper's fixed protocols (``protocol.rule`` off) run ``budget`` episodes, or stop at
    ``protocol.successes`` successful ones, and check only the final result.
    """
    done: list[Episode] = []
    best: _Checked[Result] | None = None
    last: Hashable = None
    turn = list(starts)
    for i in range(budget):
        number = learner.episodes
        done.append(episode(seed * 1000 + number, turn[number % len(turn)]))
        if on_episode is not None:
            on_episode(i, done[-1])
        if not protocol.rule:
            if protocol.successes is not None:
                if sum(e.success for e in done) >= protocol.successes:
                    break
            continue
        if not done[-1].success:
            continue
        found = candidate()
        if found is None or found[0] == last:
            continue
        last, result = found
        verdict = check(result)
        if best is None or verdict.key() > best.check.key():
            best = _Checked(result, verdict)
        if verdict.complete:
            return done, best, True
        turn = [s for s in starts if s in verdict.failing_starts()] or list(starts)
    if not protocol.rule:
        found = candidate()
        if found is not None:
            best = _Checked(found[1], check(found[1]))
            return done, best, best.check.complete
    return done, best, False


def prepare_learner(
    loaded: LoadedTask, key: str, method: str | None, actions: list[str], seed: int, resume: bool
) -> Learner:
    spec = loaded.task.learning
    learner = make_learner(method or spec.method, actions, spec, seed)
    state = read_state(ltm_path(loaded.path))  # a broken LTM file is refused before learning
    if resume:
        saved = state.get(key)
        if saved is None:
            raise InvalidInput(f"nothing saved for '{key}' in {ltm_path(loaded.path)} to resume")
        if saved.get("method") != learner.method:
            raise InvalidInput(f"the saved learner of '{key}' used --method {saved.get('method')}")
        learner.load_json(saved)
    return learner


def _find_dbm(task: Task, ap: str) -> tuple[str, str]:
    for sbm_name, sbm in task.sbms.items():
        for dbm in sbm.dbms:
            if dbm.ap == ap:
                return sbm_name, dbm.name
    raise InvalidInput(f"no DBM runs action pattern '{ap}', so it has no subgoal to learn towards")


def _encoder(task: Task, ap: str) -> str:
    spec = task.action_patterns.get(ap)
    policy = getattr(spec, "policy", None)
    if policy is not None:
        return str(policy.state)
    if "fig11" in task.state_encoders or len(task.state_encoders) != 1:
        if "fig11" not in task.state_encoders:
            raise InvalidInput(
                "add a 'state_encoders: fig11:' entry (the Fig. 11 state) to learn APs"
            )
        return "fig11"
    return next(iter(task.state_encoders))


def learn_ap(
    loaded: LoadedTask,
    world: World,
    ap: str,
    *,
    method: str | None = None,
    episodes: int | None = None,
    seed: int = 0,
    start: str | None = None,
    resume: bool = False,
    on_episode: OnEpisode | None = None,
    protocol: Protocol = Protocol(),
) -> LearnRun:
    """Learn action pattern ``ap`` from scratch (Sec. 5.4) inside the whole task, up to the
    stopping rule: with the greedy policy in its place, the task reaches its goal from every
    start and seed (reaching the AP's subgoal is not enough: a turn that lines the box up
    against a wall reaches it, and the push after it fails)."""
    task = loaded.task
    if ap not in task.action_patterns:
        raise InvalidInput(
            f"unknown action pattern '{ap}' (known: {', '.join(task.action_patterns)})"
        )
    sbm, dbm = _find_dbm(task, ap)
    encoder_name = _encoder(task, ap)
    interp = Interpreter(task, loaded.path.parent)
    encoder = interp.encoders[encoder_name]
    key = f"ap:{ap}"
    learner = prepare_learner(loaded, key, method, list(task.primitives), seed, resume)
    goal = [interp.signal_index[name] for name in subgoal(task, sbm, dbm)]
    reduces = dict(task.action_patterns[ap].reduces)
    trial = PolicyTrial(ap, learner, encoder, goal, task.learning.hold, reduces)
    starts = [start] if start else world_starts(task)
    limit = task.learning.max_steps

    def check(table: dict[str, str]) -> Verification:
        policy = PolicyAP(ap, encoder, table, None, reduces)
        seeds = check_seeds(task.learning.check_seeds)
        return verify(interp, world, starts, seeds, patterns={ap: policy})

    def candidate() -> tuple[Hashable, dict[str, str]] | None:
        table = greedy_policy(learner)
        return (tuple(sorted(table.items())), table) if table else None

    done, best, verified = _learn_until_verified(
        learner,
        episodes or task.learning.episodes,
        starts,
        seed,
        lambda s, st: run_ap_episode(interp, world, trial, seed=s, start=st, max_steps=limit),
        candidate,
        check,
        on_episode,
        protocol,
    )
    if best is None:
        why = [f"no episode with '{ap}' learning reached the task's goal"]
        return LearnRun(key, learner, done, [], loaded.document.text, why_not=why)
    why = [] if verified else [f"with this '{ap}' the task fails from: {_misses(best.check)}"]
    edits = [policy_edit(ap, encoder_name, best.result)]
    text = apply_edits(loaded.document, edits)
    return LearnRun(key, learner, done, edits, text, [], best.check, verified, why)


def greedy_policy(learner: Learner) -> dict[str, str]:
    """The policy a learner has learned: for SPRL the actions of its model's shortest paths
    to the goal (Fig. 7), for every state in the LTM; for the Q-learning baselines the
    greedy action of every state with a positive Q."""
    if isinstance(learner, Sprl):
        return {s: a for s, a, _ in learner.ltm.shortest_path_tuples()}
    return learner.q.greedy()


def _misses(check: Verification) -> str:
    return ", ".join(str(s) for s in check.scores if s.successes < s.runs)


def alone(task: Task, sbm: str) -> Task:
    """The task with only SBM ``sbm``: learning it with no other SBM competing."""
    return task.model_copy(update={"sbms": {sbm: task.sbms[sbm]}})


def learnable_sbm(task: Task, sbm: str, method: str | None) -> SbmSpec:
    """The spec of an SBM whose DBM sequence can be learned by ``method``, else InvalidInput."""
    spec = task.sbms.get(sbm)
    if spec is None:
        raise InvalidInput(f"unknown SBM '{sbm}' (known: {', '.join(task.sbms)})")
    if spec.learn is None or spec.goal is None:
        raise InvalidInput(f"SBM '{sbm}' needs 'goal' and 'learn: {{pfs, aps}}' to learn DBMs")
    if (method or task.learning.method) != "sprl":
        raise InvalidInput("inserting DBMs (Fig. 8) needs the LTM reliabilities of --method sprl")
    return spec


def learn_sbm(
    loaded: LoadedTask,
    world: World,
    sbm: str,
    *,
    method: str | None = None,
    episodes: int | None = None,
    seed: int = 0,
    start: str | None = None,
    resume: bool = False,
    compete: bool = False,
    on_episode: OnEpisode | None = None,
    protocol: Protocol = Protocol(),
) -> LearnRun:
    """Learn the DBM sequence of ``sbm`` (Sec. 5.5) and the Fig. 8 nodes to insert, up to the
    stopping rule: the learned DBMs reach the SBM's goal from every start and seed.

    With ``compete`` the task's other SBMs compete during the episodes and the checks, as in
    Sec. 5.5 (another SBM takes over when its drive wins); else ``sbm`` runs alone.
    """
    task = loaded.task
    spec = learnable_sbm(task, sbm, method)
    assert spec.learn is not None and spec.goal is not None
    setting = task if compete else alone(task, sbm)
    interp = Interpreter(setting, loaded.path.parent)
    key = f"sbm:{sbm}"
    learner = prepare_learner(loaded, key, "sprl", list(spec.learn.aps), seed, resume)
    assert isinstance(learner, Sprl)
    goal, limit = spec.goal, task.learning.max_steps
    explorer = SequenceExplorer(interp, learner, sbm, spec.learn.pfs, task.learning.ap_max_steps)
    starts = [start] if start else world_starts(task)
    trained = [start] if start else (list(spec.learn.starts) or starts)

    def nodes() -> list[LearnedNode]:
        return grow_in_tree(learner.ltm, task.learning.threshold, usable=lambda s: s != NO_PF)

    def candidate() -> tuple[Hashable, list[LearnedNode]] | None:
        found = nodes()
        return (tuple((n.state, n.action, n.next_state) for n in found), found) if found else None

    def check(found: list[LearnedNode]) -> Verification:
        text = apply_edits(loaded.document, sbm_edits(task, sbm, found, learner))
        learned = load_text(loaded, text)
        greedy = Interpreter(learned if compete else alone(learned, sbm), loaded.path.parent)
        seeds = check_seeds(task.learning.check_seeds)
        return verify(greedy, world, starts, seeds, max_steps=limit, until=[goal])

    done, best, verified = _learn_until_verified(
        learner,
        episodes or task.learning.episodes,
        trained,
        seed,
        lambda s, st: run_dbm_episode(
            interp, world, explorer, goal=goal, seed=s, start=st, max_steps=limit
        ),
        candidate,
        check,
        on_episode,
        protocol,
    )
    found = best.result if best is not None else nodes()
    edits = sbm_edits(task, sbm, found, learner) if found else []
    text = apply_edits(loaded.document, edits) if edits else loaded.document.text
    why = [] if verified else _unlearned_states(learner, found, task.learning.threshold)
    if best is not None and not verified:
        why.append(f"the learned DBMs miss the goal '{goal}' from: {_misses(best.check)}")
    check_ = None if best is None else best.check
    return LearnRun(key, learner, done, edits, text, found, check_, verified, why)


def sbm_edits(task: Task, sbm: str, found: list[LearnedNode], learner: Learner) -> list[Edit]:
    return dbm_edits(task, sbm, found, episodes=learner.episodes, method=learner.method)


def _unlearned_states(learner: Sprl, found: list[LearnedNode], threshold: float) -> list[str]:
    """Each state the LTM saw that has no learned path to the goal, with its best tuple."""
    placed = {n.state for n in found}
    out = []
    for state in learner.ltm.graph:
        if state in placed or state in (GOAL, NO_PF):
            continue
        tuples = [(v, a, t) for s, a, t, v, _ in learner.ltm.tuples() if s == state]
        v, a, t = max(tuples, default=(0.0, "-", "-"))
        out.append(
            f"no learned path to the goal from state '{state}' (its most reliable tuple, "
            f"{a} -> {t}, has v_LTM {v:.2f}; a DBM needs more than {threshold})"
        )
    return out
