"""Running the console command in a subprocess, checking its one-line errors, and the
processes it leaves (Linux ``/proc``)."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def run(*args, cwd=REPO):
    return subprocess.run(list(args), cwd=cwd, capture_output=True, text=True, timeout=600)


def cli(*args):
    return run(str(BIN / "trifinger-hrl"), *args)


def assert_bad_input(proc, needle):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0]
    assert "Traceback" not in proc.stderr


def descendants(pid: int) -> set[int]:
    """Every process below ``pid``."""
    parent_of = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent_of[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError):
            continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parent_of.items() if parent in frontier} - found
        found |= frontier
    return found


def alive(pid: int) -> bool:
    """``pid`` runs (and is not a zombie)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def ray_workers(pid: int, name: str) -> list[int]:
    """Ray's worker processes below ``pid`` that run ``name`` (a task or an actor class:
    Ray titles the process ``ray::NAME``)."""
    title = f"ray::{name}".encode()
    workers = []
    for child in descendants(pid):
        try:
            if Path(f"/proc/{child}/cmdline").read_bytes().startswith(title):
                workers.append(child)
        except OSError:
            continue
    return workers
