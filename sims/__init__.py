"""Simulated worlds; each implements :class:`ethobt.dsl.world.World`.

Importing ``sims`` registers its four backends (:mod:`ethobt.sims.backends`) in
:mod:`ethobt.dsl.registry`; an installed copy also declares them as ``ethobt.worlds`` entry points.
"""

from __future__ import annotations

from collections.abc import Mapping

from pydantic import BaseModel

from ethobt.dsl import registry
from ethobt.dsl.world import Primitive, World
from ethobt.sims.backends import BUILTIN_WORLDS

for _kind in BUILTIN_WORLDS:
    registry.register_world(_kind)


def make_world(
    backend: str,
    *,
    primitives: Mapping[str, Primitive],
    seed: int = 0,
    start: str | None = None,
    params: BaseModel | None = None,
    **fields: object,
) -> World:
    """Build a registered world by backend name (a plug-in's too).

    ``params`` is the backend's parameter model as a loaded task validated it
    (:attr:`ethobt.dsl.loading.LoadedTask.world_params`); ``fields`` that the model declares
    are validated into it (over ``params``), once, as is a model of another backend; the other
    ``fields`` (a window, snapshots) go to the builder as they are.
    """
    kind = registry.world(backend)
    declared = {k: v for k, v in fields.items() if k in kind.params.model_fields}
    extra = {k: v for k, v in fields.items() if k not in declared}
    if params is None or declared or not isinstance(params, kind.params):
        given = {} if params is None else params.model_dump(exclude_unset=True)
        params = kind.params.model_validate({**given, **declared})
    return kind.build(primitives, seed=seed, start=start, params=params, **extra)
