"""The core install is what the robot needs: ``pip install .`` with no extras, Python 3.10–3.12.

A fresh virtual environment of each supported interpreter present gets ``pip install .``
(no extras), then ``trifinger-hrl run`` drives the stand-in robot frontend. The
simulators, torch and matplotlib must be absent and must not be needed.
"""

import subprocess

import pytest

from interpreters import REPO, STANDIN, fresh_venv, interpreter, setup_cfg, standin_env
from trifinger_hrl.extras import EXTRA_OF_MODULE

SUPPORTED = ("3.10", "3.11", "3.12")
EXTRAS_ONLY = tuple(EXTRA_OF_MODULE)  # none of them may be installed by the core


def test_requires_python_matches_the_checked_interpreters():
    import tomllib

    requires = setup_cfg()["options"]["python_requires"]
    assert requires == f">={SUPPORTED[0]},<3.{int(SUPPORTED[-1].split('.')[1]) + 1}"
    tools = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]
    assert tools["ruff"]["target-version"] == "py" + SUPPORTED[0].replace(".", "")


@pytest.mark.slow
@pytest.mark.parametrize("version", SUPPORTED)
def test_core_install_runs_the_robot_loop_without_the_extras(tmp_path, version):
    python = interpreter(version)
    if python is None:
        pytest.skip(f"no Python {version} interpreter on this machine (PATH or ~/.pyenv)")
    bin_dir = fresh_venv(python, tmp_path / "venv", str(REPO))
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
    env = standin_env(PYTHONPATH=str(STANDIN))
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
