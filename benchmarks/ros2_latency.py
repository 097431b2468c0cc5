"""Latency of the ros2 world on loopback: from a percept message to the cmd_vel it causes.

    python benchmarks/ros2_latency.py [--starts left right low_battery docked]

The robot is ``ethobt ros2 sim`` (a :class:`ethobt.ros2.sim.SimNode` in a child process, lock
step): it timestamps the moment it has published a step's percepts and the moment the next
``cmd_vel`` reaches it; the difference is the latency (DDS there and back, the world's
freshness check, one tick of the interpreter and the publish); "one way + ethobt" is from the
sending of the tick's last percept (its DDS source timestamp) to the command. Each rate runs
tasks/pbig_charging_ros2.yaml from every start (a fresh robot each), then the peer: a bare rclpy
node that answers each ``/odom`` with a Twist at once, with no tree, measured in the same run
against the same robot. A tick is *missed* when its command follows the previous one by more
than 1.5 tick periods (the rate was not held for it): in lock step a tick lasts a period plus
the round trip (the world waits a period after its command, the sim node a period after it
came), so a tick is missed whenever the round trip exceeds half a period. Target: p99
under 2 ms at 100 Hz.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TASK = ROOT / "tasks" / "pbig_charging_ros2.yaml"
TARGET_MS, TARGET_RATE = 2.0, 100.0


def robot(start: str, rate: float) -> None:
    """The child: the sim node until SIGINT, then its latencies and command times as JSON."""
    from ethobt.ros2.sim import SimNode

    node = SimNode("kinematic", start, 0, rate)
    print("ready", flush=True)
    try:
        node.spin()
    except KeyboardInterrupt:
        pass
    finally:
        print(json.dumps({"latency_ns": node.latencies_ns, "cmd_ns": node.commands_ns}), flush=True)
        node.close()


def _child(start: str, rate: float, env: dict[str, str]) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, __file__, "--robot", start, "--rate", str(rate)],
        env=env, stdout=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    return proc


def _collect(proc: subprocess.Popen[str]) -> dict[str, list[int]]:
    os.killpg(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    data: dict[str, list[int]] = json.loads(out.strip().splitlines()[-1])
    return data


def ethobt_episode(start: str, rate: float, env: dict[str, str]) -> dict[str, list[int]]:
    from ethobt import Interpreter, load_task
    from ethobt.dsl import registry

    loaded = load_task(TASK)
    params = loaded.world_params.model_copy(update={"rate": rate})
    proc = _child(start, rate, env)
    try:
        world = registry.world("ros2").build(loaded.task.primitive_table(), params=params)
        inside: list[int] = []
        act = world.act

        def timed(primitive: str) -> object:
            """One way and ethobt: the last percept's sending (its DDS source timestamp) to this
            command (wall clock)."""
            last = max(m[2] for m in world._messages.values())
            out = act(primitive)
            inside.append(world.commanded_ns - last)
            return out

        world.act = timed
        try:
            result = Interpreter(loaded.task).run(world)
        finally:
            world.close()
        assert result.success, result.message
    finally:
        data = _collect(proc)
    data["inside_ns"] = inside
    data["latency_ns"] = data["latency_ns"][1:-1]  # the reset's idle percepts; the closing stop
    data["cmd_ns"] = data["cmd_ns"][:-1]
    return data


def peer_episode(start: str, rate: float, env: dict[str, str], ticks: int) -> dict[str, list[int]]:
    """A bare rclpy node: a Twist for every /odom, nothing in between."""
    from ethobt.ros2 import contract
    from ethobt.ros2.node import OwnNode, qos

    proc = _child(start, rate, env)
    own = OwnNode("peer")
    twist = contract.message_class(contract.TWIST)
    pub = own.node.create_publisher(twist, "/cmd_vel", qos())
    sent = [0]

    def answer(_: object) -> None:
        if sent[0] < ticks:
            msg = twist()
            msg.angular.z = 0.1
            pub.publish(msg)
            sent[0] += 1

    own.node.create_subscription(contract.message_class(contract.ODOMETRY), "/odom", answer, qos())
    try:
        own.spin_until(lambda: sent[0] >= ticks, timeout=ticks / rate * 3 + 10)
        time.sleep(0.1)
    finally:
        own.close()
        data = _collect(proc)
    data["latency_ns"] = data["latency_ns"][1:]
    return data


def summary(runs: list[dict[str, list[int]]], rate: float) -> tuple[float, float, int, int]:
    lat = np.concatenate([np.asarray(r["latency_ns"], dtype=float) for r in runs]) / 1e6
    missed = sum(int(np.sum(np.diff(np.asarray(r["cmd_ns"])) > 1.5e9 / rate)) for r in runs)
    return float(np.percentile(lat, 50)), float(np.percentile(lat, 99)), missed, len(lat)


def inside(runs: list[dict[str, list[int]]]) -> str:
    ms = np.concatenate([np.asarray(r["inside_ns"], dtype=float) for r in runs]) / 1e6
    return f"p50 {np.percentile(ms, 50):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", help=argparse.SUPPRESS)
    ap.add_argument("--rate", type=float, default=10.0, help=argparse.SUPPRESS)
    ap.add_argument("--starts", nargs="+", default=["left", "right", "low_battery", "docked"])
    ap.add_argument("--rates", nargs="+", type=float, default=[10.0, 100.0])
    args = ap.parse_args()
    if args.robot:
        robot(args.robot, args.rate)
        return
    env = {**os.environ, "ROS_DOMAIN_ID": str(1 + os.getpid() % 100),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONPATH": str(ROOT)}  # fmt: skip
    os.environ.update(env)
    load = os.getloadavg()[0]
    print(f"loopback, ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, nice {os.nice(0)}, load {load:.2f}")
    print(f"{'rate':>6} {'who':>7} {'ticks':>6} {'p50 ms':>8} {'p99 ms':>8} {'missed':>7}")
    verdict = None
    for rate in args.rates:
        mine = [ethobt_episode(s, rate, env) for s in args.starts]
        p50, p99, missed, n = summary(mine, rate)
        print(f"{rate:>6g} {'ethobt':>7} {n:>6} {p50:>8.3f} {p99:>8.3f} {missed:>7}")
        print(f"{'':>6} of which percept sent -> cmd_vel out (one way + ethobt): {inside(mine)}")
        peer = [peer_episode(args.starts[0], rate, env, n // len(args.starts))]
        q50, q99, qmissed, qn = summary(peer, rate)
        print(f"{rate:>6g} {'peer':>7} {qn:>6} {q50:>8.3f} {q99:>8.3f} {qmissed:>7}")
        print(f"{'':>6} ratio ethobt to peer: p50 {p50 / q50:.2f}x, p99 {p99 / q99:.2f}x")
        if rate == TARGET_RATE:
            verdict = p99 < TARGET_MS
    print(f"load at the end {os.getloadavg()[0]:.2f}")
    if verdict is not None:
        mark = "MET" if verdict else "MISSED"
        print(f"{mark}: p99 latency at {TARGET_RATE:g} Hz under {TARGET_MS:g} ms")


if __name__ == "__main__":
    main()
