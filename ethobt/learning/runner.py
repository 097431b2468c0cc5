"""Learning runs behind ``ethobt learn``: episodes, the saved LTM, the edits to the task file.

``learn_ap`` learns one action pattern from scratch over the task's primitives (Sec. 5.4 of
the ASM paper) and yields a policy table; ``learn_sbm`` learns the DBM sequence of an SBM that
has action patterns but no DBMs (Sec. 5.5) and yields Fig. 8 nodes. The learner's state
(Q table, LTM, Dyna model) is kept in ``TASK.ltm.json`` beside the task, plain JSON, so that
``--resume`` continues where the last run stopped.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ethobt.bounded import finite_json, load_json
from ethobt.errors import PathError
from ethobt.fileio import Transaction
from ethobt.interpreter import Interpreter
from ethobt.learning.episodes import Episode, run_ap_episode, run_dbm_episode
from ethobt.learning.insert import LearnedNode, grow_in_tree
from ethobt.learning.qlearning import DynaQ, QLearning
from ethobt.learning.sprl import Sprl
from ethobt.learning.states import NO_PF, subgoal_signals
from ethobt.learning.tabular import Learner
from ethobt.learning.writeback import dbm_edits, policy_edit
from ethobt.loading import LoadedTask
from ethobt.spec import LearningSpec, Task
from ethobt.world import World
from ethobt.yamlio.edit import Edit, apply_edits, write_back

METHODS: dict[str, type[Learner]] = {"sprl": Sprl, "q": QLearning, "dyna": DynaQ}
DEFAULT_STARTS = ("left", "right")  # Fig. 12: the two start configurations, alternated
OnEpisode = Callable[[int, Episode], None]


def make_learner(method: str, actions: list[str], spec: LearningSpec, seed: int) -> Learner:
    if method not in METHODS:
        raise ValueError(f"unknown method '{method}' (known: {', '.join(METHODS)})")
    return METHODS[method](actions, spec, seed)


def ltm_path(task_path: Path) -> Path:
    """Where a task's learner state is saved: ``pbig_learn.yaml`` -> ``pbig_learn.ltm.json``."""
    return task_path.with_name(task_path.stem + ".ltm.json")


@dataclass
class LearnRun:
    """The outcome of one ``learn`` call: episodes, learner and the text it would write."""

    key: str  # "ap:<name>" or "sbm:<name>"
    learner: Learner
    episodes: list[Episode]
    edits: list[Edit]
    new_text: str
    nodes: list[LearnedNode] = field(default_factory=list)

    @property
    def curve(self) -> list[int]:
        return [e.steps for e in self.episodes]

    def diff(self, loaded: LoadedTask) -> str:
        name = str(loaded.path)
        return "".join(
            difflib.unified_diff(
                loaded.document.text.splitlines(keepends=True),
                self.new_text.splitlines(keepends=True),
                fromfile=name,
                tofile=name,
            )
        )


def _starts(start: str | None, configured: list[str]) -> list[str]:
    return [start] if start else (list(configured) or list(DEFAULT_STARTS))


def _episodes(
    learner: Learner,
    count: int,
    starts: list[str],
    seed: int,
    one: Callable[[int, str], Episode],
    on_episode: OnEpisode | None,
    successes: int | None = None,
) -> list[Episode]:
    """Run up to ``count`` episodes (seeded by the learner's episode number, starts in turn),
    stopping early once ``successes`` of them reached the goal."""
    done: list[Episode] = []
    for i in range(count):
        number = learner.episodes
        episode = one(seed * 1000 + number, starts[number % len(starts)])
        done.append(episode)
        if on_episode is not None:
            on_episode(i, episode)
        if successes is not None and sum(e.success for e in done) >= successes:
            break
    return done


def _prepare(
    loaded: LoadedTask, key: str, method: str | None, actions: list[str], seed: int, resume: bool
) -> Learner:
    spec = loaded.task.learning
    learner = make_learner(method or spec.method, actions, spec, seed)
    if resume:
        saved = _read_state(ltm_path(loaded.path)).get(key)
        if saved is None:
            raise ValueError(f"nothing saved for '{key}' in {ltm_path(loaded.path)} to resume")
        if saved.get("method") != learner.method:
            raise ValueError(f"the saved learner of '{key}' used --method {saved.get('method')}")
        learner.load_json(saved)
    return learner


def _find_dbm(task: Task, ap: str) -> tuple[str, str]:
    for sbm_name, sbm in task.sbms.items():
        for dbm in sbm.dbms:
            if dbm.ap == ap:
                return sbm_name, dbm.name
    raise ValueError(f"no DBM runs action pattern '{ap}', so it has no subgoal to learn towards")


def _encoder(task: Task, ap: str) -> str:
    spec = task.action_patterns.get(ap)
    policy = getattr(spec, "policy", None)
    if policy is not None:
        return str(policy.state)
    if "fig11" in task.state_encoders or len(task.state_encoders) != 1:
        if "fig11" not in task.state_encoders:
            raise ValueError(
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
    successes: int | None = None,
) -> LearnRun:
    """Learn action pattern ``ap`` from scratch (Sec. 5.4); the result is a policy table.

    With ``successes``, stop once that many episodes reached the subgoal (the paper's trials:
    failed ones are excluded from learning), trying at most ``episodes`` times.
    """
    task = loaded.task
    if ap not in task.action_patterns:
        raise ValueError(
            f"unknown action pattern '{ap}' (known: {', '.join(task.action_patterns)})"
        )
    sbm, dbm = _find_dbm(task, ap)
    encoder_name = _encoder(task, ap)
    interp = Interpreter(task, loaded.path.parent)
    encoder = interp.encoders[encoder_name]
    key = f"ap:{ap}"
    learner = _prepare(loaded, key, method, list(task.primitives), seed, resume)
    subgoal = subgoal_signals(interp, sbm, dbm)
    done = _episodes(
        learner,
        episodes or task.learning.episodes,
        _starts(start, []),
        seed,
        lambda episode_seed, episode_start: run_ap_episode(
            interp,
            world,
            learner,
            sbm=sbm,
            dbm=dbm,
            encoder=encoder,
            subgoal=subgoal,
            seed=episode_seed,
            start=episode_start,
            max_steps=task.learning.max_steps,
            hold=task.learning.hold,
        ),
        on_episode,
        successes,
    )
    table = learner.q.greedy()
    if not table:  # no episode reached the subgoal: nothing to write
        return LearnRun(key, learner, done, [], loaded.document.text)
    edits = [policy_edit(ap, encoder_name, table, next(iter(task.primitives)))]
    return LearnRun(key, learner, done, edits, apply_edits(loaded.document, edits))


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
    on_episode: OnEpisode | None = None,
) -> LearnRun:
    """Learn the DBM sequence of ``sbm`` (Sec. 5.5) and the Fig. 8 nodes to insert."""
    task = loaded.task
    spec = task.sbms.get(sbm)
    if spec is None:
        raise ValueError(f"unknown SBM '{sbm}' (known: {', '.join(task.sbms)})")
    if spec.learn is None or spec.goal is None:
        raise ValueError(f"SBM '{sbm}' needs 'goal' and 'learn: {{pfs, aps}}' to learn DBMs")
    if (method or task.learning.method) != "sprl":
        raise ValueError("inserting DBMs (Fig. 8) needs the LTM reliabilities of --method sprl")
    interp = Interpreter(task, loaded.path.parent)
    key = f"sbm:{sbm}"
    learner = _prepare(loaded, key, "sprl", list(spec.learn.aps), seed, resume)
    assert isinstance(learner, Sprl)
    goal, pfs = spec.goal, list(spec.learn.pfs)
    done = _episodes(
        learner,
        episodes or task.learning.episodes,
        _starts(start, spec.learn.starts),
        seed,
        lambda episode_seed, episode_start: run_dbm_episode(
            interp,
            world,
            learner,
            pfs=pfs,
            goal=goal,
            seed=episode_seed,
            start=episode_start,
            max_steps=task.learning.max_steps,
            ap_max_steps=task.learning.ap_max_steps,
        ),
        on_episode,
    )
    nodes = grow_in_tree(learner.ltm, task.learning.threshold, usable=lambda s: s != NO_PF)
    edits = dbm_edits(task, sbm, nodes, episodes=learner.episodes, method=learner.method)
    text = apply_edits(loaded.document, edits) if edits else loaded.document.text
    return LearnRun(key, learner, done, edits, text, nodes)


def _read_state(path: Path) -> dict[str, Any]:
    if not path.exists():
        return {}
    try:
        data = load_json(path, what="LTM file")
    except PathError as err:
        raise PathError(path, f"cannot read the saved LTM: {err.message}") from None
    learners = data.get("learners") if isinstance(data, dict) else None
    if not isinstance(learners, dict):
        raise PathError(path, "is not an ethobt LTM file")
    return learners


def save(loaded: LoadedTask, run: LearnRun) -> tuple[Path | None, Path]:
    """Write the learned nodes into the task file (``.bak`` kept) and the LTM beside it, as one
    transaction: after a crash both are old or both are new (:class:`ethobt.fileio.Transaction`).

    Returns (the backup, or None when the text did not change; the LTM file).
    """
    path = ltm_path(loaded.path)
    learners = _read_state(path)
    learners[run.key] = run.learner.to_json()
    state = {"ethobt_ltm": 1, "task": loaded.task.name, "learners": learners}
    with Transaction() as tx:
        backup = None
        if run.new_text != loaded.document.text:
            backup = write_back(loaded.document, run.new_text, tx)
        tx.stage(path, json.dumps(finite_json(state), indent=1, sort_keys=True) + "\n")
    return backup, path
