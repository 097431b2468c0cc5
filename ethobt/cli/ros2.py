"""``ethobt ros2 sim``: a built-in world as a ROS 2 node (the ``[ros2]`` extra; docs/ros2.md)."""

from __future__ import annotations

from typing import Annotated

import typer

from ethobt.cli.boundary import Boundary, fail
from ethobt.cli.choices import parse_world
from ethobt.cli.common import errors

ros2_app = typer.Typer(
    cls=Boundary,
    help="ROS 2: a simulated robot node for the ros2 world.",
    no_args_is_help=True,
)


@ros2_app.command()
def sim(
    world: Annotated[
        str, typer.Option(help="a built-in mobile world (kinematic | bullet)", parser=parse_world())
    ] = "kinematic",
    start: Annotated[str | None, typer.Option(help="named start configuration")] = None,
    seed: Annotated[int, typer.Option(min=0, help="world seed")] = 0,
    rate: Annotated[
        float,
        typer.Option(min=0.1, max=1000.0, help="tick rate in Hz, the task's world.params.rate"),
    ] = 10.0,
    sim_time: Annotated[
        bool, typer.Option(help="publish /clock, one tick per command (use_sim_time)")
    ] = False,
    param: Annotated[
        list[str] | None,
        typer.Option(help="a world parameter, KEY=VALUE (e.g. motion_noise=0.05); repeatable"),
    ] = None,
    goals: Annotated[
        str,
        typer.Option(help="the /ethobt/hold action server: ok | reject | abort | mute | deaf "
                     "(faulty servers, for tests; docs/ros2.md)"),
    ] = "ok",
    steps: Annotated[
        int | None, typer.Option(min=1, help="exit after this many primitives (tests)")
    ] = None,
) -> None:
    """Run a built-in world as a ROS 2 node on the topics of docs/ros2.md; it takes cmd_vel."""
    try:
        from ethobt.ros2.sim import SimNode
    except ImportError as err:
        fail(f"ethobt ros2 sim needs the [ros2] extra (pip install 'ethobt[ros2]'): {err}")
    from ethobt.ros2.hold import MODES

    if goals not in MODES:
        fail(f"--goals: expected one of {', '.join(MODES)}, got '{goals}'")
    node = SimNode(world, start, seed, rate, sim_time, _params(param or []), goals)
    try:
        errors().print(f"{node.describe} (Ctrl-C stops)", highlight=False)
        node.spin(lambda: steps is None or node.steps < steps)
    finally:
        node.close()


def _params(given: list[str]) -> dict[str, object]:
    """``KEY=VALUE`` pairs: numbers and true/false as such, the rest as text (the world's
    parameter model validates them)."""
    out: dict[str, object] = {}
    for pair in given:
        key, eq, text = pair.partition("=")
        if not eq or not key:
            fail(f"--param: expected KEY=VALUE, got '{pair}'")
        lowered = text.strip().lower()
        value: object = lowered == "true" if lowered in ("true", "false") else text
        try:
            value = float(text)
        except ValueError:
            pass
        out[key.strip()] = value
    return out
