"""The shard runner: order, retry of a dead or failing shard, resume from stored results,
and the same numbers on local processes, inline and on a local Ray instance."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from ethobt.scale.shards import (
    PROGRESS_STEP,
    ShardError,
    load_result,
    report_progress,
    run_shards,
    save_result,
)


def square_noise(spec: tuple[int, str]) -> list[float]:
    """A seeded task: the same spec gives the same numbers anywhere."""
    seed, _ = spec
    return (np.random.default_rng(seed).random(3) ** 2).tolist()


def dies_once(spec: tuple[int, str]) -> list[float]:
    """Kills its own process the first time per seed."""
    seed, folder = spec
    marker = Path(folder) / f"tried{seed}"
    if not marker.exists():
        marker.touch()
        os._exit(3)
    return square_noise(spec)


def counted(spec: tuple[int, str]) -> list[float]:
    """Records that it ran."""
    seed, folder = spec
    (Path(folder) / f"ran{seed}").touch()
    return square_noise(spec)


def reports_progress(spec: tuple[int, str]) -> list[float]:
    """Says it is a quarter, half, then all done, then 10,000 times a tiny bit more."""
    for done in (0.25, 0.5, 1.0):
        report_progress(done)
    for i in range(10_000):
        report_progress(1.0 + i * 1e-6)
    return square_noise(spec)


def always_fails(spec: tuple[int, str]) -> list[float]:
    raise ValueError(f"bad spec {spec[0]}")


def _specs(tmp_path: Path, n: int = 4) -> tuple[list[tuple[int, str]], list[str]]:
    return [(s, str(tmp_path)) for s in range(n)], [f"seed{s}" for s in range(n)]


def test_results_come_back_in_spec_order_on_every_local_backend(tmp_path: Path) -> None:
    specs, keys = _specs(tmp_path)
    expected = [square_noise(s) for s in specs]
    assert run_shards(square_noise, specs, keys, backend="inline") == expected
    assert run_shards(square_noise, specs, keys, backend="local", jobs=2) == expected


def test_a_shard_whose_process_dies_is_run_again(tmp_path: Path) -> None:
    specs, keys = _specs(tmp_path, 3)
    out = run_shards(dies_once, specs, keys, backend="local", jobs=2, retries=1)
    assert out == [square_noise(s) for s in specs]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tried0", "tried1", "tried2"]


def test_a_shard_that_fails_every_try_names_itself(tmp_path: Path) -> None:
    specs, keys = _specs(tmp_path, 2)
    for backend in ("inline", "local"):
        with pytest.raises(ShardError, match=r"shard seed0 failed 2 times: .*bad spec 0"):
            run_shards(always_fails, specs, keys, backend=backend, jobs=1, retries=1)


def test_stored_results_are_loaded_not_run_again(tmp_path: Path) -> None:
    store = tmp_path / "store"
    specs, keys = _specs(tmp_path, 3)
    store.mkdir()
    save_result(store, "seed1", [9.0])
    out = run_shards(counted, specs, keys, backend="local", jobs=2, store=store)
    assert out[1] == [9.0] and out[0] == square_noise(specs[0])
    assert not (tmp_path / "ran1").exists() and (tmp_path / "ran2").exists()
    assert load_result(store, "seed2") == square_noise(specs[2])
    (tmp_path / "ran0").unlink()
    done: list[str] = []
    again = run_shards(counted, specs, keys, store=store, on_done=lambda k, _: done.append(k))
    assert again == out and not (tmp_path / "ran0").exists() and done == keys


def test_a_running_shards_progress_reaches_the_caller_thinned(tmp_path: Path) -> None:
    specs, keys = _specs(tmp_path, 2)
    for backend in ("inline", "local"):
        seen: dict[str, list[float]] = {key: [] for key in keys}
        run_shards(reports_progress, specs, keys, backend=backend, jobs=2,
                   on_progress=lambda key, done, seen=seen: seen[key].append(done))
        for key in keys:
            assert seen[key][:3] == [0.25, 0.5, 1.0]
            assert len(seen[key]) <= 3 + 0.01 / PROGRESS_STEP + 1  # steps of 1e-6 are thinned
    report_progress(0.5)  # outside a shard: dropped


def test_bad_backend_and_duplicate_keys_are_refused(tmp_path: Path) -> None:
    specs, _ = _specs(tmp_path, 2)
    with pytest.raises(ValueError, match="backend"):
        run_shards(square_noise, specs, ["a", "b"], backend="spark")
    with pytest.raises(ValueError, match="own key"):
        run_shards(square_noise, specs, ["a", "a"])


@pytest.fixture(scope="module")
def ray_instance():  # type: ignore[no-untyped-def]
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'ethobt[ray]'")
    here = str(Path(__file__).parent)  # the workers import this module's tasks
    path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": path}},
    )
    yield ray
    ray.shutdown()


def test_ray_gives_the_same_numbers_and_reruns_a_shard_whose_worker_died(
    ray_instance: object, tmp_path: Path
) -> None:
    specs, keys = _specs(tmp_path, 3)
    expected = run_shards(square_noise, specs, keys, backend="local")
    assert run_shards(square_noise, specs, keys, backend="ray") == expected
    assert run_shards(dies_once, specs, keys, backend="ray", retries=1) == expected


def test_an_rnnpb_experiment_gives_the_same_numbers_on_ray(ray_instance: object) -> None:
    from ethobt.rnnpb.experiment import ExperimentConfig, run_experiment

    config = ExperimentConfig(
        networks=4, iterations=30, eval_every=10, checkpoints=(0,), seed=7, shard_size=2,
        recognize_iterations=10,
    )
    local = run_experiment(config, backend="local", jobs=2)
    on_ray = run_experiment(config, backend="ray")
    assert np.array_equal(local.e_goal, on_ray.e_goal)
    assert np.array_equal(local.imitation.e_goal, on_ray.imitation.e_goal)
    assert local.summary()["success"] == on_ray.summary()["success"]
