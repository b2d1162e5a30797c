"""Ray as the engine of parallel episodes: the results of one process, a start and stop
that leave nothing behind, Ctrl-C, and a two-node cluster on loopback."""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from cli_helpers import BIN, alive, assert_bad_input, cli, descendants, ray_workers
from trifinger_hrl.evaluation.evaluate import evaluate, seeded_trajectories
from trifinger_hrl.parallel import local_workers, run_tasks

#: Ray's tests run one at a time, on one pytest-xdist worker (``--dist loadgroup``)
pytestmark = pytest.mark.xdist_group("ray")

SHORT = {"n_steps": 1000, "backend": "mujoco", "progress": False}


def _episodes(report) -> list[tuple]:
    return [(e.seed, e.score, e.drops, e.steps) for e in report.episodes]


def test_one_worker_runs_in_this_process_and_the_default_is_one_per_core():
    assert [r for _, r in run_tasks(os.getpid, [(), ()], workers=1)] == [os.getpid()] * 2
    assert local_workers(None, 100) == os.cpu_count()
    assert local_workers(8, 3) == 3 and local_workers(0, 0) == 1


@pytest.mark.slow
def test_ray_gives_the_episodes_of_one_process_and_leaves_nothing_behind(tmp_path, monkeypatch):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))  # where Ray would leave a token
    ray_tmp_before = Path("/tmp/ray").exists()
    children_before = descendants(os.getpid())
    trajectories = seeded_trajectories(3, 20)
    alone = evaluate("heuristic", trajectories, tmp_path / "alone", workers=1, **SHORT)
    # two Ray workers: lockstep batches of 2 and 1 episodes instead of one of 3
    on_ray = evaluate("heuristic", trajectories, tmp_path / "ray", workers=2, **SHORT)
    assert on_ray.workers == 2
    assert _episodes(on_ray) == _episodes(alone)
    assert not (home / ".ray").exists()  # (matplotlib keeps its font cache there)
    assert Path("/tmp/ray").exists() == ray_tmp_before
    left = {pid for pid in descendants(os.getpid()) - children_before if alive(pid)}
    assert not left, "Ray's processes outlived the run"


def test_an_unreachable_cluster_is_a_one_line_error(tmp_path):
    command = ["evaluate", "--backend", "mujoco", "--n", "1", "--steps", "10", "--no-replay"]
    proc = cli(*command, "--address", "127.0.0.1:1", "--out", str(tmp_path))
    assert_bad_input(proc, "no Ray cluster at 127.0.0.1:1")
    assert_bad_input(cli(*command, "--address", "cluster", "--out", str(tmp_path)), "HOST:PORT")


@pytest.mark.slow
def test_ctrl_c_stops_every_ray_worker(tmp_path):
    command = [str(BIN / "trifinger-hrl"), "evaluate", "--n", "2", "--no-replay"]
    proc = subprocess.Popen(
        [*command, "--workers", "2", "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 180
    while len(ray_workers(proc.pid, "_run_task")) < 2:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "the two episodes never started"
        time.sleep(0.5)
    below = descendants(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    deadline = time.monotonic() + 30
    while any(alive(pid) for pid in below):
        assert time.monotonic() < deadline, "Ray's workers outlived Ctrl-C"
        time.sleep(0.2)
    assert not (tmp_path / "report.json").exists()


def _namespaces_available() -> bool:
    """A network and process namespace of our own (root, or user namespaces)."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    probe = ["unshare", "-n", "-p", "-f", "--mount-proc", "true"]
    return subprocess.run(probe, capture_output=True).returncode == 0


#: the task that reports where a cluster worker found the package, and on which node
WHERE = """
import json, sys, time
import ray
from trifinger_hrl.parallel import run_tasks

def where():
    import trifinger_hrl
    time.sleep(2)  # long enough for the scheduler to use both nodes
    return trifinger_hrl.__file__, ray.get_runtime_context().get_node_id()

print(json.dumps([r for _, r in run_tasks(where, [()] * 4, 2, sys.argv[1])]))
"""

#: two Ray nodes on loopback in a network namespace: a head and one more that joins it,
#: with token authentication as a shared cluster has it (the token in $HOME/.ray)
CLUSTER = """
set -e
ip link set lo up
ray get-auth-token --generate > /dev/null
ray start --head --port=6390 --num-cpus=1 --include-dashboard=false \
    --temp-dir="$RAY_TMP" --disable-usage-stats > "$WORK/head.log" 2>&1
ray start --address=127.0.0.1:6390 --num-cpus=1 > "$WORK/node.log" 2>&1
trifinger-hrl evaluate --policy heuristic --backend mujoco --n 3 --seed 20 --steps 1000 \
    --workers 2 --address 127.0.0.1:6390 --out "$WORK/eval" > "$WORK/eval.log" 2>&1
python "$WORK/where.py" 127.0.0.1:6390 > "$WORK/where.json"
ray stop --force > /dev/null 2>&1
"""


@pytest.mark.slow
@pytest.mark.skipif(not _namespaces_available(), reason="needs unshare -n -p (root)")
def test_a_two_node_cluster_gives_the_episodes_of_one_process(tmp_path):
    (tmp_path / "where.py").write_text(WHERE)
    ray_tmp = tempfile.mkdtemp(prefix="ray")  # short: Ray's socket paths must stay < 108 bytes
    env = {
        **os.environ,
        "WORK": str(tmp_path),
        "RAY_TMP": ray_tmp,
        "HOME": str(tmp_path),
        "PATH": f"{BIN}:{os.environ['PATH']}",
        "RAY_USAGE_STATS_ENABLED": "0",
    }
    env.pop("RAY_ADDRESS", None)
    # -p -f: when the script ends, every process it started ends with it
    try:
        proc = subprocess.run(
            ["unshare", "-n", "-p", "-f", "--mount-proc", "bash", "-c", CLUSTER],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
    finally:
        shutil.rmtree(ray_tmp, ignore_errors=True)
    logs = "".join(p.read_text() for p in tmp_path.glob("*.log"))
    assert proc.returncode == 0, proc.stderr + logs
    trajectories = seeded_trajectories(3, 20)
    alone = evaluate("heuristic", trajectories, tmp_path / "alone", workers=1, **SHORT)
    on_cluster = json.loads((tmp_path / "eval" / "report.json").read_text())["episodes"]
    assert [(e["seed"], e["score"], e["drops"], e["steps"]) for e in on_cluster] == _episodes(alone)
    places = json.loads((tmp_path / "where.json").read_text())
    assert len({node for _, node in places}) == 2  # both nodes ran tasks
    # the workers imported the copy that Ray shipped, not this checkout
    installed = str(Path(sys.modules["trifinger_hrl"].__file__).parent)
    assert all("runtime_resources" in path and installed not in path for path, _ in places)
