"""`colcon build` of this repository as the robot images build user code, then ./run.

colcon runs ``setup.py`` with the environment's own setuptools, not pip's isolated one,
so each image is stood in for by a fresh virtual environment of its Python with its
setuptools pinned (ROS 2 Humble: Python 3.10, setuptools 59.6.0; Jazzy: Python 3.12,
setuptools 68.1.2), colcon-core and the core dependencies. A build counts only when
the install space holds the whole package: every module and model, the version and the
``trifinger-hrl`` command, and ``./run`` drives the stand-in robot from it. An image
whose Python is absent here is skipped with the reason.
"""

import fnmatch
import glob
import importlib.metadata
import shutil
import subprocess
from pathlib import Path

import pytest
import tomllib

from interpreters import (
    REPO,
    STANDIN,
    core_requirements,
    fresh_venv,
    interpreter,
    setup_cfg,
    standin_env,
)

METADATA = setup_cfg()
NAME = METADATA["metadata"]["name"]
VERSION = METADATA["metadata"]["version"]
#: (Python, setuptools) of the robot images
IMAGES = {"humble": ("3.10", "59.6.0"), "jazzy": ("3.12", "68.1.2")}
COLCON_CORE = "colcon-core==0.21.3"


def _package_files(root: Path) -> list[str]:
    """The package's modules and models below ``root`` (the folder holding trifinger_hrl)."""
    files = [*root.glob(f"{NAME}/**/*.py"), *root.glob(f"{NAME}/models/*")]
    return sorted(str(p.relative_to(root)) for p in files)


SOURCE_FILES = _package_files(REPO / "src")


def test_metadata_has_one_source_and_the_built_package_agrees_with_it():
    """setup.cfg holds the metadata; pyproject.toml declares none that could disagree;
    the project's own environment was built from it."""
    assert "project" not in tomllib.loads((REPO / "pyproject.toml").read_text())
    # colcon reads setup.cfg instead of running setup.py only for a literal `setup()`.
    assert "setup()" in (REPO / "setup.py").read_text()
    dist = importlib.metadata.distribution(NAME)
    assert dist.version == VERSION
    assert [r for r in dist.requires if "extra ==" not in r] == [
        r.replace("; ", ";").replace(";", "; ") for r in core_requirements()
    ]
    (script,) = [e for e in dist.entry_points if e.group == "console_scripts"]
    assert f"{script.name} = {script.value}" in METADATA["options.entry_points"]["console_scripts"]
    extras = [e for e in METADATA["options.extras_require"]]
    assert sorted(dist.metadata.get_all("Provides-Extra")) == sorted(extras)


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


@pytest.fixture(scope="module", params=sorted(IMAGES))
def image(request, tmp_path_factory):
    """The bin/ of a fresh environment standing in for one robot image."""
    python_version, setuptools_version = IMAGES[request.param]
    python = interpreter(python_version)
    if python is None:
        pytest.skip(f"no Python {python_version} on this machine (PATH or ~/.pyenv): "
                    f"the {request.param} image's colcon build is not checked")  # fmt: skip
    folder = tmp_path_factory.mktemp(request.param)
    bin_dir = fresh_venv(python, folder / "venv", f"setuptools=={setuptools_version}",
                         COLCON_CORE, *core_requirements())  # fmt: skip
    probe = subprocess.run([str(bin_dir / "python"), "-c", "import setuptools as s; "
                            "print(s.__version__)"], capture_output=True, text=True)  # fmt: skip
    assert probe.stdout.strip() == setuptools_version  # nothing above upgraded it
    return bin_dir


def colcon_build(tmp_path, bin_dir, *options):
    """A copy of the repository's tracked files built as the only package of a new
    workspace in ``tmp_path``; the build's output, the install space and the source."""
    source = tmp_path / "src" / NAME
    shutil.copytree(REPO, source, ignore=ignored_by_git(REPO))
    # colcon's python build never downloads; should anything try, it fails here at once.
    env = standin_env(PIP_NO_INDEX="1", http_proxy="http://127.0.0.1:9",
                      https_proxy="http://127.0.0.1:9")  # fmt: skip
    cmd = [str(bin_dir / "colcon"), "--log-base", "log", "build", "--paths", str(source)]
    cmd += ["--build-base", "build", "--install-base", "install", *options]
    done = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    assert f"Finished <<< {NAME}" in output, output
    assert "Searching for" not in output and "Downloading" not in output, output
    return tmp_path / "install", source


def _in_install_space(install, bin_dir, *command):
    """``command`` run in the environment that sourcing the install space gives."""
    script = '. "$1/local_setup.sh" && shift && exec "$@"'
    return subprocess.run(
        ["bash", "-c", script, "bash", str(install), *command],
        cwd=install.parent,
        env=standin_env(PYTHONPATH=str(STANDIN), PATH=f"{bin_dir}:/usr/bin:/bin"),
        capture_output=True,
        text=True,
        timeout=300,
    )


_WHERE = (
    "import importlib.metadata as m, importlib.util as u, pathlib; "
    f"print(m.version('{NAME}')); print(pathlib.Path(u.find_spec('{NAME}').origin).parents[1])"
)


@pytest.mark.slow
@pytest.mark.parametrize("symlink", [False, True], ids=["plain", "symlink-install"])
def test_colcon_build_installs_the_whole_package_and_run_works(image, tmp_path, symlink):
    install, source = colcon_build(tmp_path, image, *(["--symlink-install"] if symlink else []))
    prefix = install / NAME
    assert (prefix / "share" / "colcon-core" / "packages" / NAME).is_file()
    where = _in_install_space(install, image, "python", "-c", _WHERE)
    assert where.returncode == 0, where.stderr
    version, root = where.stdout.split()
    assert version == VERSION
    if symlink:  # the build space links back to the sources
        assert Path(root, NAME).resolve() == (source / "src" / NAME).resolve()
    else:
        (site,) = glob.glob(str(prefix / "lib" / "python*" / "*-packages"))
        assert Path(root) == Path(site)
    assert _package_files(Path(root)) == SOURCE_FILES
    assert (prefix / "bin" / "trifinger-hrl").is_file()
    # colcon keeps the source space clean.
    assert not list((source / "src").glob("*.egg-info")) and not (source / "build").exists()

    log = tmp_path / "run_log.npz"
    run = _in_install_space(
        install, image, str(source / "run"), "[[0, [0, 0, 0.06]]]", "--steps", "3000",
        "--log", str(log),
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    assert "stand-in frontend: 3000 actions, 0 unsafe" in run.stdout, run.stdout
    assert log.is_file()
