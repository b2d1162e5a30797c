"""The core install is what the robot needs: ``pip install .`` with no extras, oldest Python.

A fresh virtual environment of the oldest supported interpreter gets ``pip install .``
(no extras), then ``trifinger-hrl run`` drives the stand-in robot frontend. The
simulators, torch and matplotlib must be absent and must not be needed.
"""

import glob
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from trifinger_hrl.extras import EXTRA_OF_MODULE

REPO = Path(__file__).resolve().parents[1]
STANDIN = Path(__file__).resolve().parent / "standin"
OLDEST = "3.10"
EXTRAS_ONLY = tuple(EXTRA_OF_MODULE)  # none of them may be installed by the core


def _interpreter(version: str) -> str | None:
    """A Python ``version`` interpreter on this machine (PATH or pyenv), or None."""
    candidates = [shutil.which(f"python{version}")]
    candidates += sorted(glob.glob(os.path.expanduser(f"~/.pyenv/versions/{version}*/bin/python")))
    for candidate in filter(None, candidates):
        probe = subprocess.run(
            [candidate, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
            capture_output=True,
            text=True,
            check=False,
        )
        if probe.returncode == 0 and probe.stdout.strip() == version:
            return candidate
    return None


def test_requires_python_matches_the_oldest_checked_interpreter():
    import tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert project["project"]["requires-python"].startswith(f">={OLDEST}")
    assert project["tool"]["ruff"]["target-version"] == "py" + OLDEST.replace(".", "")


@pytest.mark.slow
def test_core_install_runs_the_robot_loop_without_the_extras(tmp_path):
    python = _interpreter(OLDEST)
    if python is None:
        pytest.skip(f"no Python {OLDEST} interpreter on this machine (PATH or ~/.pyenv)")
    venv = tmp_path / "venv"
    subprocess.run([python, "-m", "venv", str(venv)], check=True)
    bin_dir = venv / "bin"
    install = subprocess.run(
        [str(bin_dir / "python"), "-m", "pip", "install", "--quiet", str(REPO)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    absent = subprocess.run(
        [
            str(bin_dir / "python"),
            "-c",
            "import importlib.util, sys; "
            f"print([m for m in {EXTRAS_ONLY!r} if importlib.util.find_spec(m)])",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert absent.stdout.strip() == "[]", f"the core install pulled {absent.stdout}"
    env = dict(os.environ, PYTHONPATH=str(STANDIN), TRIFINGER_STANDIN_STATIC="1")
    log = tmp_path / "log.npz"
    run = subprocess.run(
        [str(bin_dir / "trifinger-hrl"), "run", "[[0, [0, 0, 0.06]]]", "--steps", "300"]
        + ["--log", str(log)],
        env=env,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "stand-in frontend: 300 actions, 0 unsafe" in run.stdout and log.is_file()
    demo = subprocess.run(
        [str(bin_dir / "trifinger-hrl"), "demo", "--steps", "300"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert demo.returncode == 3, demo.stderr
    assert demo.stderr.count("\n") == 1 and "pip install 'trifinger_hrl[" in demo.stderr
