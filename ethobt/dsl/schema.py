"""The JSON Schema of a task file (``ethobt/ethobt.schema.json``), from :class:`Task` and the
registry: choices and action-pattern kinds are the registered kinds', so the schema cannot
drift from them (``ethobt schema``; a test checks the committed file).
"""

from __future__ import annotations

from typing import Any, Literal, Union, cast

from pydantic import Field, create_model

from ethobt.dsl import registry
from ethobt.dsl.spec import LearningSpec, Name, Strict, Task, WorldSpec


def _choices(model: type[Strict], key: str, names: list[str]) -> type[Strict]:
    """``model`` with field ``key`` narrowed to ``Literal[names]``: the choices of a schema."""
    choice: Any = cast(Any, Literal)[tuple(names)]  # a type made at run time, from the registry
    field: dict[str, Any] = {key: (choice, model.model_fields[key])}
    return create_model(model.__name__, __base__=model, __doc__=model.__doc__, **field)


def schema_models(plugins: bool = False) -> tuple[type[Strict], type[Strict]]:
    """:class:`WorldSpec` and :class:`LearningSpec` as the schema and reference show them:
    the backend and method are choices of the registry's kinds (built-in ones only unless
    ``plugins``)."""
    world = _choices(WorldSpec, "backend", list(registry.worlds(plugins)))
    learning = _choices(LearningSpec, "method", registry.learner_names(plugins))
    return world, learning


def json_schema(plugins: bool = False) -> dict[str, object]:
    """The JSON Schema of a task file (``ethobt/ethobt.schema.json``), from :class:`Task` and
    the registry: the world backends, action-pattern kinds and learning methods of ethobt
    (``plugins``: and of the installed plug-ins)."""
    world, learning = schema_models(plugins)
    kinds = tuple(k.model for k in registry.patterns(plugins).values())
    any_kind: Any = cast(Any, Union)[kinds]  # types made at run time, from the registry
    task = create_model(
        "Task",
        __base__=Task,
        __doc__=Task.__doc__,
        world=(world, Field(default_factory=world)),
        action_patterns=(cast(Any, dict)[Name, any_kind], Field(default_factory=dict)),
        learning=(learning, learning()),
    )
    schema = task.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = "https://ethobt.dev/schemas/ethobt.schema.json"
    schema["title"] = "ethobt task file"
    return schema
