"""Several SBMs' DBM sequences learned at once, as in the paper (Sec. 5.5).

``ethobt learn T --sbm A --sbm B``: every episode runs the whole task with every SBM
competing by eq. (5); each learned SBM has its own SPRL learner and its own
:class:`~ethobt.learning.episodes.SequenceExplorer` on the explore branch of Fig. 5, so each
SBM explores when its drive wins. An SBM whose goal ends the run (``terminal``, the default)
closes its episode with the run; one whose goal does not (``terminal: false``) closes a
successful episode each time its goal becomes active after it chose, and an open one as
failed when the run ends.

Episode k runs the world with seed ``1000·seed + k`` from the world's starts in turn. The
stopping rule is the one check of the whole task: with every learned SBM's Fig. 8 nodes
written, the task reaches its goal from every start for every check seed.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

from ethobt.dsl.loading import LoadedTask
from ethobt.dsl.registry import Action
from ethobt.dsl.world import Percepts, World
from ethobt.dsl.yamlio.edit import Edit, apply_edits
from ethobt.engine.interpreter import Interpreter
from ethobt.learning.batched import run_episode
from ethobt.learning.episodes import Episode, SequenceExplorer
from ethobt.learning.insert import LearnedNode, grow_in_tree
from ethobt.learning.results import LearnRun, load_text
from ethobt.learning.runner import OnEpisode, learnable_sbm, prepare_learner, sbm_edits
from ethobt.learning.sprl import Sprl
from ethobt.learning.states import NO_PF
from ethobt.learning.verify import Verification, check_seeds, verify, world_starts


class Explorers:
    """The explore hook of Fig. 5 for several SBMs: each SBM's own explorer, None for others
    (those run their ``explore`` AP)."""

    def __init__(self, explorers: Mapping[str, SequenceExplorer]) -> None:
        self.by_sbm = dict(explorers)

    def __call__(self, sbm: str, percepts: Percepts) -> Action:
        explorer = self.by_sbm.get(sbm)
        return None if explorer is None else explorer(sbm, percepts)

    @property
    def choices(self) -> int:
        return sum(e.choices + e.reached for e in self.by_sbm.values())


def learn_sbms(
    loaded: LoadedTask,
    world: World,
    sbms: Sequence[str],
    *,
    method: str | None = None,
    episodes: int | None = None,
    seed: int = 0,
    start: str | None = None,
    resume: bool = False,
    on_episode: OnEpisode | None = None,
) -> LearnRun:
    """Learn the DBM sequences of ``sbms`` together, every SBM of the task competing, up to
    the stopping rule (or the budget). The run's ``learner`` is the first SBM's; the others
    are in ``others`` (saved beside it under ``sbm:NAME``)."""
    task = loaded.task
    specs = {name: learnable_sbm(task, name, method) for name in sbms}
    interp = Interpreter(task, loaded.path.parent)
    learners: dict[str, Sprl] = {}
    explorers: dict[str, SequenceExplorer] = {}
    for name, spec in specs.items():
        assert spec.learn is not None and spec.goal is not None
        learner = prepare_learner(loaded, f"sbm:{name}", "sprl", list(spec.learn.aps), seed, resume)
        assert isinstance(learner, Sprl)
        goal = None if spec.terminal else interp.signal_index[spec.goal]
        learners[name] = learner
        explorers[name] = SequenceExplorer(
            interp, learner, name, spec.learn.pfs, task.learning.ap_max_steps, goal
        )
    hook = Explorers(explorers)
    starts = [start] if start else world_starts(task)
    limit = task.learning.max_steps

    def nodes() -> dict[str, list[LearnedNode]]:
        threshold = task.learning.threshold
        return {
            name: grow_in_tree(ltm.ltm, threshold, usable=lambda s: s != NO_PF)
            for name, ltm in learners.items()
        }

    def edits(found: Mapping[str, list[LearnedNode]]) -> list[Edit]:
        out: list[Edit] = []
        for name, chosen in found.items():
            if chosen:
                out += sbm_edits(task, name, chosen, learners[name])
        return out

    def check(found: Mapping[str, list[LearnedNode]]) -> Verification:
        learned = load_text(loaded, apply_edits(loaded.document, edits(found)))
        greedy = Interpreter(learned, loaded.path.parent)
        seeds = check_seeds(task.learning.check_seeds)
        return verify(greedy, world, starts, seeds, max_steps=limit)

    done: list[Episode] = []
    best: tuple[dict[str, list[LearnedNode]], Verification] | None = None
    last: object = None
    verified = False
    for k in range(episodes or task.learning.episodes):
        clock = time.perf_counter()
        result = run_episode(
            interp,
            world,
            seed=seed * 1000 + k,
            start=starts[k % len(starts)],
            max_steps=limit,
            explorer=hook,
            observers=list(explorers.values()),
        )
        chose = hook.choices
        reason = result.reason if chose else "no_trial"
        seconds = time.perf_counter() - clock
        done.append(Episode(result.success and chose > 0, reason, chose, result.steps, seconds))
        if on_episode is not None:
            on_episode(k, done[-1])
        if not done[-1].success:
            continue
        found = nodes()
        shape = {n: [(x.state, x.action, x.next_state) for x in f] for n, f in found.items()}
        if not any(found.values()) or shape == last:
            continue
        last = shape
        verdict = check(found)
        if best is None or verdict.key() > best[1].key():
            best = (found, verdict)
        if verdict.complete:
            verified = True
            break
    found = best[0] if best is not None else nodes()
    chosen = edits(found)
    text = apply_edits(loaded.document, chosen) if chosen else loaded.document.text
    why: list[str] = []
    if not verified:
        missing = [n for n in sbms if not found.get(n)]
        why = [f"no learned path to the goal of SBM '{n}' yet" for n in missing]
        if best is not None:
            misses = ", ".join(str(s) for s in best[1].scores if s.successes < s.runs)
            why.append(f"the learned task misses its goal from: {misses}")
    first, *rest = sbms
    return LearnRun(
        f"sbm:{first}",
        learners[first],
        done,
        chosen,
        text,
        [node for name in sbms for node in found.get(name, [])],
        None if best is None else best[1],
        verified,
        why,
        others={f"sbm:{name}": learners[name] for name in rest},
    )
