"""The learner's saved state, ``TASK.ltm.json`` beside the task, and writing a run back.

The task file (its learned nodes) and the LTM file are written as one transaction
(:class:`ethobt.base.fileio.Transaction`), so that ``--resume`` finds both old or both new.
"""

from __future__ import annotations

import json
from pathlib import Path

from ethobt.base.bounded import finite_json, load_json
from ethobt.base.errors import PathError
from ethobt.base.fileio import Transaction
from ethobt.dsl.loading import LoadedTask
from ethobt.dsl.yamlio.edit import write_back
from ethobt.learning.results import LearnRun
from ethobt.learning.tabular import LearnerState


def ltm_path(task_path: Path) -> Path:
    """Where a task's learner state is saved: ``pbig_learn.yaml`` -> ``pbig_learn.ltm.json``."""
    return task_path.with_name(task_path.stem + ".ltm.json")


def read_state(path: Path) -> dict[str, LearnerState]:
    """The saved learners by key (``ap:NAME``, ``sbm:NAME``); a broken file is refused."""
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


def read_online(path: Path) -> dict[str, object]:
    """The record of learning while a task runs (:mod:`ethobt.learning.online`), by key."""
    if not path.exists():
        return {}
    data = load_json(path, what="LTM file")
    online = data.get("online") if isinstance(data, dict) else None
    return online if isinstance(online, dict) else {}


def save(
    loaded: LoadedTask, run: LearnRun, online: dict[str, object] | None = None
) -> tuple[Path | None, Path]:
    """Write the learned nodes into the task file (``.bak`` kept) and the LTM beside it, as one
    transaction: after a crash both are old or both are new
    (:class:`ethobt.base.fileio.Transaction`). ``online`` is the record of learning while the
    task runs, kept beside the learners.

    Returns (the backup, or None when the text did not change; the LTM file).
    """
    path = ltm_path(loaded.path)
    learners = read_state(path)
    for key, learner in {run.key: run.learner, **run.others}.items():
        learners[key] = learner.to_json()
    state: dict[str, object] = {"ethobt_ltm": 1, "task": loaded.task.name, "learners": learners}
    if online is not None:
        state["online"] = online
    with Transaction() as tx:
        backup = None
        if run.new_text != loaded.document.text:
            backup = write_back(loaded.document, run.new_text, tx)
        tx.stage(path, json.dumps(finite_json(state), indent=1, sort_keys=True) + "\n")
    return backup, path
