"""Simulated worlds; each implements :class:`ethobt.dsl.world.World`.

Importing ``sims`` registers its four backends (:mod:`ethobt.sims.backends`) in
:mod:`ethobt.dsl.registry`; an installed copy also declares them as ``ethobt.worlds`` entry points.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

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
    **params: Any,
) -> World:
    """Build a registered world by backend name (a plug-in's too)."""
    return registry.world(backend).build(primitives, seed=seed, start=start, **params)
