"""Load a task file: YAML with positions -> pydantic model -> reference checks.

Every problem becomes a :class:`~ethobt.base.errors.TaskFileError` that names the file,
line and column of the key or value at fault.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from ethobt.base.errors import EthobtError, TaskFileError
from ethobt.dsl import registry
from ethobt.dsl.checks import check_references, check_world
from ethobt.dsl.spec import Task
from ethobt.dsl.yamlio.document import YamlDocument
from ethobt.dsl.yamlio.reader import load_yaml
from ethobt.dsl.yamlio.traps import explain_traps


class TaskValidationError(EthobtError):
    """One or more positioned errors in a task file; ``str()`` gives one line per error."""

    def __init__(self, errors: list[TaskFileError]):
        super().__init__("\n".join(map(str, errors)))
        self.errors = errors


@dataclass
class LoadedTask:
    """A validated task with the document it came from (for positions and write-back)."""

    task: Task
    document: YamlDocument
    #: ``world.params`` as the backend's model, validated once (defaults filled in)
    world_params: BaseModel

    @property
    def path(self) -> Path:
        return self.document.path


#: Errors whose message already says what is wrong and where (no field name in front).
_SELF_EXPLAINED = {"unknown_key", "pattern_kind", "world_backend", "dsl_version", "expression"}


def _message(err: ErrorDetails) -> str:
    kind = err["type"]
    if kind == "extra_forbidden":
        return f"unknown key '{err['loc'][-1]}'"
    if kind == "missing":
        return f"missing required key '{err['loc'][-1]}'"
    msg = str(err["msg"])
    msg = msg[len("Value error, ") :] if msg.startswith("Value error, ") else msg
    field = next((str(k) for k in reversed(err["loc"]) if isinstance(k, str)), None)
    if kind in _SELF_EXPLAINED or field is None:
        return msg
    return f"'{field}': {msg}"


def _loc(err: ErrorDetails) -> tuple[tuple[str | int, ...], bool]:
    """Where to point for a pydantic error: the offending key itself for unknown keys,
    the enclosing mapping for missing ones (yamlio skips union-member labels)."""
    loc = tuple(err["loc"])
    if err["type"] in ("extra_forbidden", "unknown_key"):
        return loc, True
    if err["type"] == "missing":
        return loc[:-1], False
    return loc, False


def _pydantic_errors(doc: YamlDocument, error: ValidationError) -> list[TaskFileError]:
    out: list[TaskFileError] = []
    seen: set[tuple[int, int, str]] = set()
    for err in error.errors():
        loc, key = _loc(err)
        offset = int((err.get("ctx") or {}).get("offset", 0))
        item = doc.error(loc, _message(err), key=key, offset=offset)
        mark = (item.line, item.col, item.message)
        if mark not in seen:
            seen.add(mark)
            out.append(item)
    return out


def load_task(path: str | Path, backend: str | None = None) -> LoadedTask:
    """Read and validate a task file; raises :class:`TaskValidationError` on any problem.

    Beyond shapes and names, the task is checked against its world backend (``backend``, else
    the file's ``world.backend``): percepts, joints, parameters and starts
    (:func:`ethobt.dsl.checks.check_world`). An unknown ``backend`` raises
    :class:`ethobt.dsl.registry.RegistryError`.
    """
    try:
        doc = load_yaml(Path(path))
    except TaskFileError as err:
        raise TaskValidationError([err]) from None
    try:
        task = Task.model_validate(doc.plain())
    except ValidationError as err:
        raise TaskValidationError(explain_traps(doc.text, _pydantic_errors(doc, err))) from None
    refs = check_references(task)
    if refs:
        raise TaskValidationError([doc.error(loc, msg) for loc, msg in refs])
    kind = registry.world(backend or task.world.backend)
    params, problems = check_world(task, kind, doc.path.parent)
    if params is None:
        raise TaskValidationError([doc.error(loc, msg, offset=at) for loc, msg, at in problems])
    if kind.name != task.world.backend:  # the run is on ``backend``: the task says so too
        world = task.world.model_copy(update={"backend": kind.name})
        task = task.model_copy(update={"world": world})
    return LoadedTask(task, doc, params)
