"""How much an idle live monitor slows a run (issue 14: target <= 10 %).

Three ways of running the same episode, interleaved round by round so that machine noise
hits all three alike, medians compared as ratios:

- ``plain``: ``Interpreter.run`` with no observer;
- ``served``: the monitor observer attached and its starlette app served by uvicorn in a
  thread of this process, no page connected;
- ``watched``: the same with one client reading the live event stream (a separate process,
  as a browser would be), so the server encodes trace lines while the run goes on.

Tasks: ``tasks/pbig_charging.yaml`` on the kinematic world, and a 4,000-DBM synthetic in-tree
(``benchmarks/synthetic.py``) fed by a seeded percept stream.
``--serve PORT`` instead serves a live run of the 4,000-DBM task for a browser.

Run: ``python benchmarks/monitor_overhead.py [--rounds 15]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import uvicorn  # noqa: E402

from benchmarks.synthetic import coinciding_stream, generate  # noqa: E402
from ethobt import Interpreter, load_task  # noqa: E402
from ethobt.dsl.world import TABLE2_PRIMITIVES, Percepts, World  # noqa: E402
from ethobt.engine.observers import EachTick, TickRecord  # noqa: E402
from ethobt.monitor.live import LiveMonitor, RunControl  # noqa: E402
from ethobt.monitor.server import bind, live_app, serve  # noqa: E402
from ethobt.sims.kinematic import KinematicWorld  # noqa: E402
from ethobt.traces.writer import TraceEncoder, TraceSource, dumps  # noqa: E402

CLIENT = """
import sys, urllib.request
with urllib.request.urlopen(sys.argv[1], timeout=600) as r:
    for line in r:
        pass
"""


class StreamWorld:
    """A world that replays a fixed percept stream (the synthetic tasks' percepts ``xk``)."""

    primitives = TABLE2_PRIMITIVES

    def __init__(self, stream: list[dict[str, float]]) -> None:
        self.stream = stream
        self.i = 0

    def reset(self, seed: int | None = None, start: str | None = None) -> Percepts:
        self.i = 0
        return self.stream[0]

    def act(self, primitive: str) -> Percepts:
        self.i = (self.i + 1) % len(self.stream)
        return self.stream[self.i]

    def close(self) -> None:
        pass


def synthetic(n_dbms: int, ticks: int) -> tuple[Interpreter, StreamWorld]:
    spec = generate(1, n_dbms, "tree", seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        loaded = load_task(spec.write(Path(tmp)))
    return Interpreter(loaded.task), StreamWorld(coinciding_stream(spec, ticks, seed=0))


class Served:
    """The monitor app for one observer, served by uvicorn in a daemon thread."""

    def __init__(self, monitor: LiveMonitor, control: RunControl) -> None:
        self.sock = bind(0)
        app = live_app(monitor, control)
        app.guard.port = self.sock.getsockname()[1]  # its Host check, as serve() does
        config = uvicorn.Config(app, log_level="warning")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )
        self.thread.start()
        while not self.server.started:
            time.sleep(0.01)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/api/events"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)


def timed(
    interp: Interpreter, world: World, steps: int, mode: str, repeat: int
) -> tuple[float, float, float]:
    """(wall, process CPU, run thread CPU) seconds of ``repeat`` runs in ``mode`` (plain |
    served | watched), setup excluded. Process CPU counts the server thread too, and not the
    machine's other load; the run thread's CPU is the tick loop's own."""
    if mode == "plain":
        start, cpu, own = time.perf_counter(), time.process_time(), time.thread_time()
        for _ in range(repeat):
            interp.run(world, max_steps=steps)
        return time.perf_counter() - start, time.process_time() - cpu, time.thread_time() - own
    control = RunControl()
    # one for all repeats (its lists just grow), its encoder built up front as run --serve does
    monitor = LiveMonitor(TraceSource(), control, interp.task)
    served = Served(monitor, control)
    client = None
    if mode == "watched":
        client = subprocess.Popen([sys.executable, "-c", CLIENT, served.url])
    time.sleep(0.5)  # the server idle (and the client connected) before the run starts
    try:
        start, cpu, own = time.perf_counter(), time.process_time(), time.thread_time()
        for _ in range(repeat):
            interp.run(world, max_steps=steps, observers=[monitor])
        return time.perf_counter() - start, time.process_time() - cpu, time.thread_time() - own
    finally:
        time.sleep(0.1)  # let the stream deliver the end
        if client is not None:
            client.kill()
            client.wait()
        served.stop()


Case = tuple[Callable[[], tuple[Interpreter, World]], int, int]  # make, max ticks, repeat


#: wall time (median and the least disturbed run), process CPU, the run thread's own CPU
METRICS = ("wall (median)", "wall (min)", "CPU", "run thread")


def _summary(samples: list[tuple[float, float, float]]) -> list[float]:
    wall, cpu, own = zip(*samples, strict=True)
    return [statistics.median(wall), min(wall), statistics.median(cpu), statistics.median(own)]


def measure(cases: Mapping[str, Case], rounds: int) -> None:
    modes = ("plain", "served", "watched")
    print(f"{rounds} interleaved rounds; slowdown against plain in {' | '.join(METRICS)}")
    for name, (make, steps, repeat) in cases.items():
        interp, world = make()
        steps = interp.run(world, max_steps=steps).steps  # warm-up; the ticks of one run
        samples: dict[str, list[tuple[float, float, float]]] = {m: [] for m in modes}
        for _ in range(rounds):
            for m in modes:
                w, c, o = timed(interp, world, steps, m, repeat)
                samples[m].append((w / repeat, c / repeat, o / repeat))
        got = {m: _summary(v) for m, v in samples.items()}
        cells = "  ".join(
            f"{m} "
            + " | ".join(
                f"{(x / p - 1) * 100:+5.1f} %" for x, p in zip(got[m], got["plain"], strict=True)
            )
            for m in modes[1:]
        )
        print(f"{name:<27} {steps:>4} ticks  plain {got['plain'][0] * 1e3:7.1f} ms  {cells}")


def line_cost(n_dbms: int = 4000) -> None:
    """Size and encoding time of one trace line of a large task (what a watched run pays)."""
    interp, world = synthetic(n_dbms, 20)
    records: list[TickRecord] = []
    interp.run(world, max_steps=20, observers=[EachTick(records.append)])
    encoder = TraceEncoder(interp.task)
    start = time.perf_counter()
    lines = [dumps(encoder.tick(r)) for r in records]
    took = (time.perf_counter() - start) / len(records)
    size = len(lines[-1]) / 1000
    print(f"one {n_dbms:,}-DBM trace line: {size:.0f} kB, encoded in {took * 1e3:.1f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--serve", type=int, metavar="PORT", help="serve a live 4,000-DBM run")
    parser.add_argument("--speed", type=float, default=5.0, help="with --serve: ticks/s")
    args = parser.parse_args()
    if args.serve is not None:
        interp, world = synthetic(4000, 200)  # the stream repeats
        control = RunControl(speed=args.speed)
        monitor = LiveMonitor(TraceSource(), control)

        def begin() -> None:
            threading.Thread(
                target=interp.run, args=(world,), kwargs={"observers": [monitor]}, daemon=True
            ).start()
            monitor.started.wait(30)

        serve(live_app(monitor, control), args.serve, on_ready=begin)
        return
    charging = ROOT / "tasks" / "pbig_charging.yaml"

    def pbig_charging() -> tuple[Interpreter, World]:
        task = load_task(charging).task
        return Interpreter(task), KinematicWorld(task.primitive_table())

    line_cost()
    measure(
        {
            "pbig_charging (kinematic)": (pbig_charging, 600, 40),
            "synthetic tree, 4,000 DBMs": (lambda: synthetic(4000, 600), 600, 1),
        },
        args.rounds,
    )


if __name__ == "__main__":
    main()
