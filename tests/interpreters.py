"""Other Python interpreters on this machine, and fresh virtual environments made with them
(the core install and the colcon build are checked on each supported Python)."""

import configparser
import glob
import os
import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STANDIN = Path(__file__).resolve().parent / "standin"


def interpreter(version: str) -> str | None:
    """A Python ``version`` ("3.10") interpreter on PATH or under ~/.pyenv, or None."""
    candidates = [shutil.which(f"python{version}")]
    candidates += sorted(glob.glob(os.path.expanduser(f"~/.pyenv/versions/{version}.*/bin/python")))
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


def setup_cfg() -> configparser.ConfigParser:
    """The package's metadata, as setuptools reads it (``%`` is not interpolated)."""
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read(REPO / "setup.cfg")
    return cfg


def core_requirements() -> list[str]:
    """``install_requires``: one requirement a line, environment markers kept."""
    return [r for r in setup_cfg()["options"]["install_requires"].splitlines() if r.strip()]


def fresh_venv(python: str, folder: Path, *packages: str) -> Path:
    """A new virtual environment of ``python`` with ``packages`` pip-installed; its bin/."""
    subprocess.run([python, "-m", "venv", str(folder)], check=True)
    bin_dir = folder / "bin"
    if packages:
        done = subprocess.run(
            [str(bin_dir / "python"), "-m", "pip", "install", "--quiet", *packages],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 0, done.stderr[-3000:]
    return bin_dir


def standin_env(**extra: str) -> dict[str, str]:
    """The environment for ``./run`` against the stand-in robot frontend, free of this
    project's own virtual environment."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(TRIFINGER_STANDIN_STATIC="1", **extra)
    return env
