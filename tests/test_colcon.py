"""`colcon build` of this repository, as the Real Robot Challenge builds user code, then ./run.

colcon-core knows a Python package only by setup.py + setup.cfg (the shim at the repository
root); pyproject.toml stays the one source of metadata. These tests need colcon-core from
PyPI (`pip install colcon-core`) and skip without it.
"""

import configparser
import fnmatch
import glob
import importlib.metadata
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

REPO = Path(__file__).resolve().parents[1]
STANDIN = Path(__file__).resolve().parent / "standin"
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
NAME = PYPROJECT["name"]


def find_colcon():
    """colcon next to this interpreter (so it builds with the same Python), else on PATH."""
    beside = Path(sys.executable).parent / "colcon"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    return shutil.which("colcon")


COLCON = find_colcon()
needs_colcon = pytest.mark.skipif(
    COLCON is None,
    reason="colcon is not installed (pip install colcon-core), so the colcon build is not tested",
)


def ignored_by_git(root):
    """shutil.copytree ignore function from root/.gitignore (plain names and `dir/` lines)."""
    patterns = [".git"]
    for line in (root / ".gitignore").read_text().splitlines():
        line = line.strip()
        if line and not line.startswith(("#", "!")):
            patterns.append(line.strip("/"))

    def ignore(_directory, names):
        return {n for n in names if any(fnmatch.fnmatch(n, p) for p in patterns)}

    return ignore


def workspace(tmp_path):
    """A colcon workspace tmp_path/src/NAME holding a copy of the repository's tracked files."""
    source = tmp_path / "src" / NAME
    shutil.copytree(REPO, source, ignore=ignored_by_git(REPO))
    assert not (source / ".venv").exists()
    return source


def colcon_build(tmp_path, source, *options):
    """`colcon build` of one package with all of colcon's output folders inside tmp_path."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # nothing of the repository's own src/ on the path
    # colcon's python build never downloads; should anything try, it fails here at once.
    env.update(PIP_NO_INDEX="1", http_proxy="http://127.0.0.1:9", https_proxy="http://127.0.0.1:9")
    cmd = [COLCON, "--log-base", str(tmp_path / "log"), "build", "--paths", str(source)]
    cmd += ["--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")]
    return subprocess.run(
        [*cmd, *options],
        cwd=tmp_path,  # colcon writes nothing into the current directory but, to be sure
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_shim_holds_only_the_name_and_it_agrees_with_pyproject():
    """setup.cfg duplicates exactly one field (colcon-core needs it); setup() takes nothing."""
    cfg = configparser.ConfigParser()
    cfg.read(REPO / "setup.cfg")
    assert cfg.sections() == ["metadata"]
    assert dict(cfg["metadata"]) == {"name": NAME}
    # colcon-core reads setup.cfg instead of running setup.py only for a literal `setup()`.
    assert "setup()" in (REPO / "setup.py").read_text()


@needs_colcon
@pytest.mark.slow
def test_colcon_build_then_run_from_the_install(tmp_path):
    source = workspace(tmp_path)
    proc = colcon_build(tmp_path, source)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output
    assert f"Finished <<< {NAME}" in output, output  # identified as a package and built
    assert "Searching for" not in output and "Downloading" not in output, output

    install = tmp_path / "install"
    prefix = install / NAME
    assert (prefix / "share" / "colcon-core" / "packages" / NAME).is_file()
    (site,) = glob.glob(str(prefix / "lib" / "python*" / "*-packages"))
    site = Path(site)

    # Metadata and files as pyproject.toml declares them.
    (info,) = site.glob(f"{NAME}-*.egg-info")
    dist = importlib.metadata.Distribution.at(info)
    assert dist.metadata["Name"] == NAME and dist.version == PYPROJECT["version"]
    assert [r for r in dist.requires if "extra ==" not in r] == PYPROJECT["dependencies"]
    assert {(e.name, e.value) for e in dist.entry_points} == set(PYPROJECT["scripts"].items())
    models = sorted(p.name for p in (REPO / "src" / NAME / "models").iterdir())
    assert sorted(p.name for p in (site / NAME / "models").iterdir()) == models
    assert (prefix / "bin" / "trifinger-hrl").is_file()
    # colcon keeps the source space clean.
    assert not list((source / "src").glob("*.egg-info")) and not (source / "build").exists()

    # ./run of the workspace copy, in the environment the workspace's local_setup.sh gives,
    # against the stand-in robot frontend.
    log = tmp_path / "run_log.npz"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(PYTHONPATH=str(STANDIN), TRIFINGER_STANDIN_STATIC="1")
    script = (
        '. "$1/local_setup.sh" && command -v trifinger-hrl && "$2" -c '
        "\"import importlib.util; print(importlib.util.find_spec('trifinger_hrl').origin)\" "
        '&& exec "$3/run" "[[0, [0, 0, 0.06]]]" --steps 300 --log "$4"'
    )
    proc = subprocess.run(
        ["bash", "-c", script, "bash", str(install), sys.executable, str(source), str(log)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    where, module = proc.stdout.splitlines()[:2]
    assert Path(where) == prefix / "bin" / "trifinger-hrl"
    assert Path(module) == site / NAME / "__init__.py"
    assert "stand-in frontend: 300 actions, 0 unsafe" in proc.stdout, proc.stdout
    assert log.is_file()


@needs_colcon
def test_symlink_install_fails_loudly(tmp_path):
    """--symlink-install runs setup.py away from pyproject.toml: an error, not an empty package."""
    proc = colcon_build(tmp_path, workspace(tmp_path), "--symlink-install")
    assert proc.returncode != 0
    assert "colcon build --symlink-install is not supported" in proc.stdout + proc.stderr
