"""Atomic writes: a unique temporary file beside the target, renamed over it on success."""

import os
import subprocess
from pathlib import Path

import pytest

from trifinger_hrl.atomic import atomic_path, write_text_atomic

REPO = Path(__file__).resolve().parents[1]
STANDIN = Path(__file__).resolve().parent / "standin"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_text_atomic(tmp_path / "report.json", "old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed mid-write")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["report.json"]


def test_temporary_names_are_unique_and_keep_the_suffix(tmp_path):
    target = tmp_path / "log.npz"
    with atomic_path(target, suffix=".npz") as first, atomic_path(target, suffix=".npz") as second:
        assert first != second and first.suffix == second.suffix == ".npz"
        assert first.parent == second.parent == tmp_path
        first.write_text("a")
        second.write_text("b")
    assert target.read_text() == "a"  # the outer one renamed last
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would, not mkstemp's 0600


def test_two_runs_in_one_folder_both_finish(tmp_path):
    """Two ./run jobs writing the same tick log (a dry run beside another) both succeed."""
    env = dict(os.environ, PYTHONPATH=str(STANDIN), TRIFINGER_STANDIN_STATIC="1")
    command = [str(REPO / "run"), "[[0, [0, 0, 0.06]]]", "--steps", "2000"]
    jobs = [
        subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outputs = [job.communicate(timeout=300)[0] for job in jobs]
    assert [job.returncode for job in jobs] == [0, 0], outputs
    assert sorted(os.listdir(tmp_path)) == ["run_log.npz"]
