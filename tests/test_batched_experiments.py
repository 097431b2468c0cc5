"""Batched experiments (ethobt/learning/batched.py): every episode, learned file and check
equals the one-at-a-time path, bit for bit, for the same seeds."""

from __future__ import annotations

import argparse
import hashlib
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import ethobt.sims
from ethobt.dsl.loading import LoadedTask, load_task
from ethobt.dsl.spec import ExplorationSpec
from ethobt.dsl.world import World
from ethobt.engine.interpreter import Interpreter
from ethobt.engine.kinds.policy import PolicyAP
from ethobt.engine.observers import RunInfo, RunResult, TickRecord
from ethobt.engine.settings import RunSettings
from ethobt.learning import Protocol, batched, learn_ap, learn_sbm, learn_sbms, save
from ethobt.learning.batch_lane import Request
from ethobt.learning.tabular import choose
from ethobt.learning.verify import check_seeds, verify, world_starts

TASKS = Path(__file__).resolve().parent.parent / "tasks"


@pytest.fixture(autouse=True)
def every_episode_batched(monkeypatch: pytest.MonkeyPatch) -> None:
    """Batch even a few episodes (by default fewer than MIN_BATCH of a task run alone)."""
    monkeypatch.setattr(batched, "MIN_BATCH", 1)


def _world(loaded: LoadedTask, batch: bool, seed: int = 0) -> World:
    spec = loaded.task.world
    made = ethobt.sims.make_world(
        spec.backend, primitives=loaded.task.primitive_table(), seed=seed, **spec.params
    )
    return batched.batchable(made, RunSettings.resolve(loaded.task)) if batch else made


def _runs(results: list) -> list[str]:
    return [repr(r) for r in results]  # every field, floats as exact reprs


@pytest.mark.parametrize("name", ["pbig_learn.yaml", "pbig_charging_learn.yaml"])
def test_a_batch_of_mixed_episodes_equals_each_single_run(name: str) -> None:
    loaded = load_task(TASKS / name)
    interp = Interpreter(loaded.task)
    starts = world_starts(loaded.task)
    goal = next(s.goal for s in loaded.task.sbms.values() if s.goal is not None)
    asks = [
        dict(seed=seed, start=start, max_steps=[None, 40, 7][seed % 3],
             until=[goal] if seed % 2 else None)
        for start in starts for seed in range(6)
    ]  # fmt: skip
    single = [interp.run(_world(loaded, False), **a) for a in asks]  # type: ignore[arg-type]
    world = _world(loaded, True)
    many = batched.run_many([Request(interp, world, **a) for a in asks])  # type: ignore[arg-type]
    assert _runs(many) == _runs(single)
    ends = {"max_steps", "goal"} if name == "pbig_learn.yaml" else {"max_steps"}
    assert {r.reason for r in single} >= ends  # (the other task's pbig has no DBMs yet)


def test_checks_with_a_replaced_policy_equal_the_single_checks() -> None:
    loaded = load_task(TASKS / "pbig_learn.yaml")
    interp = Interpreter(loaded.task)
    encoder = interp.encoders["fig11"]
    reduces = dict(loaded.task.action_patterns["turn"].reduces)
    table = {"0,0,3,3": "TURN_L", "1,1,2,1": "MOVE_F", "2,2,5,0": "TURN_R"}
    policy = PolicyAP("turn", encoder, table, None, reduces)
    starts, seeds = world_starts(loaded.task), check_seeds(4)
    one = verify(interp, _world(loaded, False), starts, seeds, patterns={"turn": policy})
    both = verify(interp, _world(loaded, True), starts, seeds, patterns={"turn": policy})
    assert both == one
    assert 0 < one.runs


def _learned_files(folder: Path, name: str, learn: str, seed: int, batch: bool) -> dict:
    path = folder / f"{seed}-{'b' if batch else 's'}" / name
    path.parent.mkdir()
    shutil.copy(TASKS / name, path)
    loaded = load_task(path)
    world = _world(loaded, batch, seed)
    if learn.startswith("ap:"):
        run = learn_ap(loaded, world, learn[3:], seed=seed, episodes=8, start="left")
    elif learn.startswith("sbm:"):
        run = learn_sbm(loaded, world, learn[4:], seed=seed, episodes=4, start="left")
    else:  # several SBMs at once, each with its own explorer and observer
        run = learn_sbms(loaded, world, learn[5:].split("+"), seed=seed, episodes=4, start="left")
    save(loaded, run)
    episodes = [(e.success, e.reason, e.steps, e.primitives) for e in run.episodes]
    files = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in path.parent.iterdir()}
    return {"episodes": episodes, "files": files, "check": str(run.check)}


@pytest.mark.parametrize(
    ("name", "learn"),
    [
        ("pbig_learn.yaml", "ap:turn"),
        ("pbig_charging_learn.yaml", "sbm:pbig"),
        ("pbig_charging_learn.yaml", "sbms:pbig+charging"),
    ],
)
def test_learning_jobs_batched_together_write_the_same_files(
    tmp_path: Path, name: str, learn: str
) -> None:
    seeds = [0, 1, 2]
    alone = [_learned_files(tmp_path, name, learn, s, False) for s in seeds]
    together = batched.map_jobs(lambda s: _learned_files(tmp_path, name, learn, s, True), seeds)
    assert together == alone
    ltm = Path(name).stem + ".ltm.json"
    assert all(name in r["files"] and ltm in r["files"] for r in alone)


def test_a_few_episodes_of_a_task_run_alone_and_give_the_same_results(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(batched, "MIN_BATCH", 16)
    loaded = load_task(TASKS / "pbig_learn.yaml")
    interp = Interpreter(loaded.task)
    world = _world(loaded, True)
    few = batched.run_many([Request(interp, world, seed, "right") for seed in range(3)])
    single = [interp.run(_world(loaded, False), seed=seed, start="right") for seed in range(3)]
    assert _runs(few) == _runs(single)


def test_a_world_without_a_batched_form_runs_one_at_a_time() -> None:
    loaded = load_task(TASKS / "pbig_learn.yaml")
    interp = Interpreter(loaded.task)
    plain = _world(loaded, False)
    assert batched.batchable(plain, RunSettings.resolve(loaded.task, backend="bullet")) is plain
    got = batched.run_episode(interp, plain, seed=3, start="left")
    assert repr(got) == repr(interp.run(_world(loaded, False), seed=3, start="left"))


def test_a_jobs_error_reaches_the_caller_after_the_others_ended() -> None:
    loaded = load_task(TASKS / "pbig_learn.yaml")
    interp = Interpreter(loaded.task)
    ended = []

    def job(k: int) -> int:
        if k == 1:
            raise ValueError("job 1 failed")
        world = _world(loaded, True)
        ended.append(batched.run_episode(interp, world, seed=k, start="left").steps)
        return k

    with pytest.raises(ValueError, match="job 1 failed"):
        batched.map_jobs(job, [0, 1, 2])
    assert len(ended) == 2


def test_an_episode_asked_for_an_unknown_start_fails_as_the_single_run_does() -> None:
    loaded = load_task(TASKS / "pbig_learn.yaml")
    interp = Interpreter(loaded.task)
    with pytest.raises(Exception) as single:
        interp.run(_world(loaded, False), seed=0, start="nowhere")
    with pytest.raises(Exception) as many:
        batched.map_jobs(
            lambda _: batched.run_episode(interp, _world(loaded, True), seed=0, start="nowhere"),
            [0],
        )
    assert str(many.value) == str(single.value)


def _square(k: int) -> int:
    return k * k


@pytest.mark.parametrize("backend", ["inline", "local"])
def test_batched_shards_return_the_jobs_results_in_job_order(tmp_path: Path, backend: str) -> None:
    from benchmarks.sharding import SHARDS_PER_WORKER, Shards

    args = argparse.Namespace(backend=backend, address=None, jobs=2, retries=0, store=tmp_path)
    jobs = list(range(11))
    with Shards(args, "files") as shards:
        got = shards.map("squares", "sq", _square, jobs, batched=True)
    assert got == [k * k for k in jobs]
    shards_made = 1 if backend == "inline" else min(11, 2 * SHARDS_PER_WORKER)
    assert len(list(tmp_path.iterdir())) == shards_made  # shards stored


def test_asm_tables_compare_finds_the_batched_tables_and_records_identical(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from benchmarks import asm_tables

    argv = ["asm_tables.py", "--seeds", "1", "--ap", "push", "--protocol", "paper",
            "--method", "sprl", "--compare", "--backend", "inline", "--store", str(tmp_path),
            "--json", str(tmp_path / "records.json")]  # fmt: skip
    monkeypatch.setattr("sys.argv", argv)
    asm_tables.main()
    out = capsys.readouterr().out
    assert "outputs identical: yes" in out
    assert "Table 3, protocol 'paper'" in out


def test_a_fixed_protocol_without_its_final_check_learns_the_same_and_runs_no_check() -> None:
    loaded = load_task(TASKS / "pbig_learn.yaml")
    runs = [
        learn_ap(loaded, _world(loaded, False), "turn", seed=3, episodes=4, start="left",
                 protocol=Protocol(rule=False, check=check))
        for check in (True, False)
    ]  # fmt: skip
    checked, unchecked = ([(e.success, e.reason, e.steps) for e in r.episodes] for r in runs)
    assert unchecked == checked
    assert runs[1].edits == runs[0].edits and runs[1].new_text == runs[0].new_text
    assert runs[1].edits  # a policy was learned, so the check had something to run
    assert runs[0].check is not None and runs[0].check.runs > 0
    assert runs[1].check is not None and runs[1].check.runs == 0 and not runs[1].verified


def test_the_softmax_choice_draws_what_numpys_choice_draws() -> None:
    """``choose`` skips ``rng.choice``'s checks of ``p`` but must pick the same index and
    leave the generator where ``rng.choice`` leaves it (learned files stay byte-identical)."""
    spec = ExplorationSpec(kind="softmax", temperature=0.1)
    draw = np.random.default_rng(7)
    for case in range(3000):
        n = int(draw.integers(1, 13))
        row = (draw.random(n) * [0.01, 0.1, 1.0, 5.0][case % 4]).tolist()
        if case % 5 == 0:
            row = [0.0] * n  # an unvisited state: all equal
        ours, numpys = np.random.default_rng(case), np.random.default_rng(case)
        for _ in range(3):
            top = max(row)
            weights = np.array([math.exp((q - top) / spec.temperature) for q in row])
            expected = int(numpys.choice(n, p=weights / weights.sum()))
            assert choose(row, spec, ours) == expected
        assert ours.random() == numpys.random()


class _Keeper:
    """An observer that keeps every record and reads it only after the run."""

    def __init__(self) -> None:
        self.records: list[TickRecord] = []

    def start(self, info: RunInfo) -> None:
        self.records = []

    def tick(self, record: TickRecord) -> None:
        self.records.append(record)

    def end(self, result: RunResult) -> None:
        pass

    def seen(self) -> list[tuple[object, ...]]:
        return [(r.tick, dict(r.percepts), r.evaluation, r.sbm, r.ap) for r in self.records]


def test_an_observer_that_keeps_its_records_reads_each_ticks_own_percepts() -> None:
    """A lane hands hooks percepts made into lists only when read: read after the tick (the
    world has moved on), they still are that tick's, as in the single loop."""
    loaded = load_task(TASKS / "pbig_learn.yaml")
    interp = Interpreter(loaded.task)
    starts = world_starts(loaded.task)
    asks = [dict(seed=seed, start=start, max_steps=30) for start in starts for seed in range(3)]
    alone = [_Keeper() for _ in asks]
    for keeper, a in zip(alone, asks, strict=True):
        interp.run(_world(loaded, False), observers=[keeper], **a)  # type: ignore[arg-type]
    together = [_Keeper() for _ in asks]
    world = _world(loaded, True)
    batched.run_many(
        [Request(interp, world, observers=[k], **a) for k, a in zip(together, asks, strict=True)]  # type: ignore[arg-type]
    )
    assert [k.seen() for k in together] == [k.seen() for k in alone]
    assert all(len(k.records) == 30 for k in alone)
