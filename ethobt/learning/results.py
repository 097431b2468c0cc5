"""What a learning run yields (:class:`LearnRun`), and how it compares with the file as read.

Before ``ethobt learn`` writes, the whole task (every SBM competing) runs greedily from every
start of the world, as read and as it would be written (:func:`compare`); a file is replaced
only by one that helps (:attr:`Comparison.helps`) unless asked.
"""

from __future__ import annotations

import difflib
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ethobt.base.fileio import write_atomic
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.spec import Task
from ethobt.dsl.world import World
from ethobt.dsl.yamlio.edit import Edit
from ethobt.engine.interpreter import Interpreter
from ethobt.learning.episodes import Episode
from ethobt.learning.insert import LearnedNode
from ethobt.learning.tabular import Learner
from ethobt.learning.verify import Verification, check_seeds, verify, world_starts


@dataclass
class LearnRun:
    """The outcome of one ``learn`` call: episodes, learner, the check, the text it would write."""

    key: str  # "ap:<name>" or "sbm:<name>"
    learner: Learner
    episodes: list[Episode]
    edits: list[Edit]
    new_text: str
    nodes: list[LearnedNode] = field(default_factory=list)
    check: Verification | None = None  # the stopping rule's check of what is written
    verified: bool = False  # the stopping rule was met
    why_not: list[str] = field(default_factory=list)  # what is still missing, in words
    written: bool = False  # set by whoever saved it
    others: dict[str, Learner] = field(default_factory=dict)  # more learners to save, by key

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


def load_text(loaded: LoadedTask, text: str) -> Task:
    """The task ``text`` (an edited version of ``loaded``) describes, validated."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / loaded.path.name
        write_atomic(path, text)
        return load_task(path, loaded.task.world.backend).task


@dataclass(frozen=True)
class Comparison:
    """The whole task, every SBM competing, as read (before) and as it would be written."""

    before: Verification
    after: Verification

    @property
    def helps(self) -> bool:
        """The learned task reaches the goal from strictly more (start, seed) checks than the
        file as read, or from all of them; a tie below all (0/3 against 0/3) does not help."""
        return self.after.complete or self.after.successes > self.before.successes


def compare(loaded: LoadedTask, run: LearnRun, world: World) -> Comparison:
    """Greedy runs of the whole task before and after the edits, from every start and seed."""
    seeds = check_seeds(loaded.task.learning.check_seeds)
    starts = world_starts(loaded.task)
    base = loaded.path.parent
    before = verify(Interpreter(loaded.task, base), world, starts, seeds)
    after = verify(Interpreter(load_text(loaded, run.new_text), base), world, starts, seeds)
    return Comparison(before, after)
