"""The built wheel, installed into a fresh virtual environment, works from any directory.

The wheel is built by pip in an isolated build environment, and the venv has no system site
packages; setuptools and the dependencies come from whatever pip is configured with here (on
the CI machine: the local wheel cache and index, no network needed). About 34 s of CPU:
marked ``install``, run by ``.ci/run``, left out locally with ``pytest -m "not install"``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.install
#: What the wheel is built from.
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE", "ethobt", "sims")


def _clean_env() -> dict[str, str]:
    """The environment without PYTHONPATH: nothing of the checkout is importable."""
    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ``bin`` folder of a fresh venv with the wheel of this checkout installed."""
    wheels = tmp_path_factory.mktemp("wheel")
    build = tmp_path_factory.mktemp("build")
    source = build / "src"  # a copy: building in the checkout would leave build/ there
    source.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(
                ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.so")
            )
        else:
            shutil.copy(ROOT / name, source / name)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-deps",
            "--wheel-dir",
            str(wheels),
            str(source),
        ],
        check=True,
        capture_output=True,
        cwd=build,
        env=_clean_env(),
    )
    (wheel,) = wheels.glob("ethobt-*.whl")
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=True, system_site_packages=False)
    bin_dir = env_dir / "bin"
    done = subprocess.run(
        [str(bin_dir / "python"), "-m", "pip", "install", "--quiet", str(wheel)],
        capture_output=True,
        text=True,
        cwd=build,
        env=_clean_env(),
    )
    assert done.returncode == 0, done.stderr
    return bin_dir


def _run(bin_dir: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(bin_dir / "ethobt"), *args], capture_output=True, text=True, cwd=cwd, env=_clean_env()
    )


def test_the_wheel_adds_no_bare_top_level_modules(installed: Path) -> None:
    (site,) = (installed.parent / "lib").glob("python3*/site-packages")
    (record,) = site.glob("ethobt-*.dist-info")
    top = {line.split("/")[0].split(",")[0] for line in (record / "RECORD").read_text().split()}
    shipped = {t for t in top if not t.endswith(".dist-info") and t not in ("..", "__pycache__")}
    assert shipped == {"ethobt"}  # ".." is bin/ethobt
    done = subprocess.run(
        [str(installed / "python"), "-m", "ethobt", "--help"], capture_output=True, text=True
    )
    assert done.returncode == 0 and "validate" in done.stdout, done.stderr


def test_the_schema_is_installed_and_current(installed: Path, tmp_path: Path) -> None:
    done = _run(installed, "schema", "--check", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "up to date" in done.stdout


@pytest.mark.parametrize("world", ["kinematic", "bullet"])
def test_a_task_runs_in_each_world_outside_the_checkout(
    installed: Path, tmp_path: Path, world: str
) -> None:
    task = tmp_path / "pbig.yaml"
    task.write_text((ROOT / "tasks" / "pbig.yaml").read_text())
    done = _run(
        installed, "run", "pbig.yaml", "--world", world, "--start", "right", "--quiet", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("success: goal of 'pbig' reached")


def test_validate_and_imitate_work_outside_the_checkout(installed: Path, tmp_path: Path) -> None:
    for task in ("arm_reach.yaml", "pbig_charging.yaml"):
        done = _run(installed, "validate", str(ROOT / "tasks" / task), cwd=tmp_path)
        assert done.returncode == 0 and done.stdout.endswith(": ok\n"), done.stderr
    done = _run(installed, "imitate", "--help", cwd=tmp_path)
    assert done.returncode == 0 and "train" in done.stdout


def test_the_wheel_carries_the_compiled_kernel_where_a_compiler_built_it(
    installed: Path, tmp_path: Path
) -> None:
    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        pytest.skip(f"no C compiler {compiler!r} here")
    demos = ROOT / "demos" / "arm2_case1.csv"
    args = ("imitate", "train", str(demos), "--kernel", "compiled", "--out", "arm.npz")
    done = _run(installed, *args, "--iterations", "5", "--networks", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "arm.npz").is_file()


def test_init_examples_and_run_work_from_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    """A newcomer's first minutes: a new task and a shipped example, no checkout in sight."""
    steps = [
        ("init", "mytask"),
        ("validate", "mytask.yaml"),
        ("run", "mytask.yaml", "--quiet"),
        ("examples",),
        ("examples", "copy", "pbig", "."),
        ("run", "pbig.yaml", "--quiet"),
    ]
    for args in steps:
        done = _run(installed, *args, cwd=tmp_path)
        assert done.returncode == 0, (args, done.stderr)
    assert done.stdout.startswith("success: goal of 'pbig' reached")
    schema = (tmp_path / "mytask.yaml").read_text().splitlines()[0].split("$schema=file://")[1]
    assert Path(schema).is_file() and installed.parent in Path(schema).parents
