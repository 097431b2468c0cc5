"""Simulated worlds; each implements :class:`ethobt.world.World`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ethobt.world import Primitive, World

BACKENDS = ("kinematic", "bullet", "arm", "arm3")


def make_world(
    backend: str,
    *,
    primitives: Mapping[str, Primitive],
    seed: int = 0,
    start: str | None = None,
    **params: Any,
) -> World:
    """Build a world by backend name; heavy simulators are imported only when asked for."""
    if backend == "kinematic":
        from sims.kinematic import KinematicWorld

        return KinematicWorld(primitives, seed=seed, start=start, **params)
    if backend == "bullet":
        from sims.bullet import BulletWorld

        return BulletWorld(primitives, seed=seed, start=start, **params)
    if backend in ("arm", "arm3"):
        from sims.arm import make_arm_world

        return make_arm_world(backend, primitives=primitives, seed=seed, start=start, **params)
    raise ValueError(f"unknown world backend '{backend}' (known: {', '.join(BACKENDS)})")
