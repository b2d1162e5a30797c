"""Subprocess smoke tests of every console command, with tiny budgets."""

import json
import os
import re
import sys

import pytest

from cli_helpers import REPO, assert_bad_input, cli, run
from trifinger_hrl.cli import EXIT_BAD_INPUT, build_parser, main
from trifinger_hrl.cli_reference import _subcommands
from trifinger_hrl.extras import EXTRA_OF_MODULE
from trifinger_hrl.planner.policies import resolve_policy_name

BAD = "[[0, [0, 0, 0.05]], [10, [0.5, 0, 0.05]]]"


@pytest.mark.parametrize(
    ("trajectory", "needle"),
    [
        (BAD, "step 1: goal [0.5, 0.0, 0.05] is outside the arena"),
        ("not json", "neither JSON text nor an existing file"),
        ("[[0, [0, 0, 0.05]", "not valid JSON"),
        ("[]", "trajectory is empty"),
    ],
)
def test_evaluate_policy_rejects_bad_trajectory(tmp_path, trajectory, needle):
    log = tmp_path / "log.p"
    proc = run(sys.executable, "evaluate_policy.py", trajectory, str(log))
    assert_bad_input(proc, needle)
    assert not log.exists()


def test_evaluate_policy_usage_and_missing_folder(tmp_path):
    assert_bad_input(run(sys.executable, "evaluate_policy.py"), "usage")
    from trifinger_hrl.task import sample_trajectory

    full = sample_trajectory(0).to_json()  # as the official runner passes it
    proc = run(sys.executable, "evaluate_policy.py", full, str(tmp_path / "no" / "log.p"))
    assert_bad_input(proc, "does not exist")


@pytest.mark.slow
def test_demo_smoke(tmp_path):
    out = tmp_path / "demo"
    proc = cli("demo", "--steps", "1500", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    score_lines = [line for line in proc.stdout.splitlines() if line.startswith("score: ")]
    assert len(score_lines) == 1 and float(score_lines[0].split()[1]) < 0
    assert (out / "tracking.png").stat().st_size > 10_000
    assert (out / "episode.mp4").stat().st_size > 1_000


@pytest.mark.slow
def test_evaluate_smoke(tmp_path):
    out = tmp_path / "eval"
    proc = cli(
        "evaluate",
        "--n",
        "2",
        "--steps",
        "1500",
        "--no-replay",
        "--workers",
        "2",
        "--out",
        str(out),
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["summary"]["n"] == 2 and report["workers"] == 2
    assert [e["seed"] for e in report["episodes"]] == [0, 1]
    for episode in report["episodes"]:
        assert (out / episode["action_log"]).is_file()
        assert (out / episode["plot"]).is_file()
        assert episode["replay_verified"] is None
    assert "mean" in (out / "report.md").read_text()
    report_path = str(out / "report.json")  # a run against itself: paired, no difference
    proc = cli("compare", "--base", report_path, "--new", report_path)
    assert proc.returncode == 0, proc.stderr
    assert "2 trajectories paired by seed (0–1)" in proc.stdout
    assert "+0.0 ± 0.0 (0.0 s.e.): tie" in proc.stdout
    assert_bad_input(cli("compare", "--base", report_path, "--new", "none.json"), "cannot read")


@pytest.mark.slow
def test_evaluate_on_mujoco_skips_the_replay(tmp_path):
    out = tmp_path / "eval"
    proc = cli("evaluate", "--backend", "mujoco", "--n", "1", "--steps", "1500", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["backend"] == "mujoco" and report["all_replays_verified"] is None
    assert report["episodes"][0]["steps"] == 1500
    assert "simulator: mujoco" in (out / "report.md").read_text()
    proc = cli("drops", str(out / "report.json"))  # when its drops came
    assert proc.returncode == 0, proc.stderr
    assert f"| all | {report['episodes'][0]['drops']} | " in proc.stdout
    assert_bad_input(cli("drops", str(tmp_path / "none.json")), "cannot read")
    proc = cli("evaluate", "--backend", "gazebo", "--out", str(tmp_path / "none"))
    assert proc.returncode == 2 and "invalid choice: 'gazebo'" in proc.stderr


def test_evaluate_rejects_bad_input(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(BAD)
    out = tmp_path / "out"
    assert_bad_input(
        cli("evaluate", "--trajectories", str(bad), "--out", str(out)), "outside the arena"
    )
    assert_bad_input(cli("evaluate", "--policy", "nope", "--out", str(out)), "known policies")
    assert_bad_input(cli("evaluate", "--steps", "100", "--out", str(out)), "--no-replay")
    assert not out.exists()


@pytest.mark.slow
def test_replay_command(tmp_path):
    assert_bad_input(cli("replay", str(tmp_path / "none.p"), BAD), "outside the arena")
    assert_bad_input(cli("replay", str(tmp_path / "none.p"), "[[0, [0, 0, 0.05]]]"), "not found")
    env_out = tmp_path / "eval"
    assert (
        cli(
            "evaluate", "--n", "1", "--steps", "300", "--no-replay", "--out", str(env_out)
        ).returncode
        == 0
    )
    trajectory_file = tmp_path / "t.json"
    from trifinger_hrl.task import sample_trajectory

    trajectory_file.write_text(sample_trajectory(0).to_json())
    proc = cli("replay", str(env_out / "action_log_00.p"), str(trajectory_file))
    assert proc.returncode == 1  # a 300-step log is not a valid official episode
    assert "replay rejected" in proc.stderr


@pytest.mark.slow
def test_bench_prints_both_timings():
    proc = cli("bench", "tick", "--ticks", "300")
    assert proc.returncode == 0, proc.stderr
    assert "control tick" in proc.stdout and "simulator step" in proc.stdout
    ratio = float(proc.stdout.strip().splitlines()[-1].split()[-1])
    assert ratio > 0
    assert_bad_input(cli("bench", "tick", "--ticks", "5"), "--ticks")
    assert_bad_input(cli("bench", "tick", "--worker-search"), "--worker-search")


@pytest.mark.slow
def test_bench_tick_counts_the_searches_of_a_worker():
    proc = cli(
        "bench", "tick", "--ticks", "300", "--dynamics", "perturbed",
        "--set", "regrasp_candidates=8", "--worker-search",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "drops: 0; control ticks over 1 ms:" in proc.stdout
    assert "re-grasp searches (worker process): started 0" in proc.stdout


@pytest.mark.slow
def test_bench_api_times_act_beside_the_perturbed_platform():
    proc = cli("bench", "api", "--ticks", "300", "--policy", "heuristic")
    assert proc.returncode == 0, proc.stderr
    assert "act + to_platform_action" in proc.stdout and "perturbed PyBullet" in proc.stdout
    rows = dict(re.split(r"\s{2,}", line, maxsplit=1) for line in proc.stdout.splitlines()[2:4])
    act_mean_us = float(rows["act + to_platform_action"].split()[0])
    step_mean_us = float(rows["simulator step"].split()[0])
    ratio = float(proc.stdout.strip().splitlines()[-1].split()[-3].rstrip(","))
    assert ratio == pytest.approx(act_mean_us / step_mean_us, abs=1e-3)


@pytest.mark.slow
def test_bench_backends_prints_both_simulators_and_the_batch_of_one():
    proc = cli("bench", "backends", "--ticks", "300", "--policy", "heuristic")
    assert proc.returncode == 0, proc.stderr
    rows = {line.split()[0]: line.split() for line in proc.stdout.splitlines() if line}
    for backend in ("pybullet", "mujoco"):
        assert all(float(value) > 0 for value in rows[backend][1:])
    # the batched loop's platform is not timed holding still
    assert all(float(value) > 0 for value in rows["mujoco-batch-1"][1:4])
    assert rows["mujoco-batch-1"][4] == "–"
    for row in rows["pybullet"], rows["mujoco"], rows["mujoco-batch-1"]:
        platform_us, control_us, loop_steps_per_s = map(float, row[1:4])
        assert loop_steps_per_s < 1e6 / (platform_us + control_us)  # whole ticks: more
    assert "speed-up mujoco / pybullet" in proc.stdout
    ratio = proc.stdout.strip().splitlines()[-1]
    assert ratio.startswith("batched loop of one / mujoco loop:") and ratio.endswith("x")


@pytest.mark.slow
def test_bench_batch_times_physics_platform_and_control():
    proc = cli("bench", "batch", "--batch", "3", "--ticks", "2000", "--policy", "heuristic")
    assert proc.returncode == 0, proc.stderr
    rows = {line[:28].strip(): line[28:].split() for line in proc.stdout.splitlines()[2:]}
    assert set(rows) == {"mj_step alone", "platform (mj_step and I/O)", "control", "loop"}
    platform_us, control_us = (
        float(rows["platform (mj_step and I/O)"][0]),
        float(rows["control"][0]),
    )
    assert float(rows["loop"][0]) == pytest.approx(platform_us + control_us, abs=0.11)
    assert 0 < float(rows["mj_step alone"][0]) < platform_us
    assert_bad_input(cli("bench", "batch", "--batch", "0"), "--batch")


@pytest.mark.slow
def test_rollout_prints_one_line_per_batch_and_the_totals():
    proc = cli("rollout", "--batch", "2", "--episodes", "3", "--steps", "300", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert [line.split(":")[0] for line in lines] == [
        "batch 1/2",
        "batch 2/2",
        "episodes",
        "mean score",
        "env-steps/s",
    ]
    assert lines[2] == "episodes: 3" and float(lines[3].split()[-1]) < 0
    assert_bad_input(cli("rollout", "--backend", "pybullet"), "mujoco only")
    assert_bad_input(cli("rollout", "--episodes", "0"), "≥ 1")
    assert_bad_input(cli("rollout", "--policy", "nope"), "unknown policy")


@pytest.mark.slow
def test_calibrate_writes_its_table_and_plot(tmp_path):
    proc = cli("calibrate", "--steps", "20001", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    table = (tmp_path / "calibration.md").read_text()
    assert "cube rest height" in table and "MuJoCo settings" in table
    rows = json.loads((tmp_path / "calibration.json").read_text())
    rest = next(r for r in rows if r["quantity"].startswith("cube rest height"))
    assert abs(rest["pybullet"] - rest["mujoco"]) < 0.1
    assert (tmp_path / "calibration.png").stat().st_size > 10_000
    assert_bad_input(cli("calibrate", "--steps", "100", "--out", str(tmp_path)), "--steps")


def test_figures_are_written(tmp_path):
    proc = cli("figures", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    for name in ("quintic.png", "contacts.png"):
        assert (tmp_path / name).stat().st_size > 10_000


@pytest.mark.slow
def test_capacity_writes_its_table(tmp_path):
    proc = cli("capacity", "map", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    table = (tmp_path / "capacity.md").read_text()
    assert table.count("| face centres |") == 9 and "best of" not in table
    rows = json.loads((tmp_path / "capacity.json").read_text())
    assert len(rows) == 9 and all(len(row["masses_g"]) == 25 for row in rows)
    assert (tmp_path / "capacity.png").stat().st_size > 20_000
    assert_bad_input(cli("capacity", "map", "--search", "-1"), "--search must be ≥ 0")
    report = tmp_path / "report.json"
    segment = {"goal_index": 0, "goal_world_m": [0.0, 0.0, 0.065], "drops": 1}
    report.write_text(
        json.dumps({"dynamics": "nominal", "episodes": [{"seed": 0, "segments": [segment]}]})
    )
    proc = cli("capacity", "margins", str(report), "--out", str(tmp_path / "m"))
    assert proc.returncode == 0, proc.stderr
    assert "| ≥ 2 | 1 | 1 | 1.00 |" in (tmp_path / "m" / "margins.md").read_text()
    assert_bad_input(cli("capacity", "margins", str(tmp_path / "none.json")), "not an evaluation")


#: every command, a mode command once per mode (``["bench", "tick"]``), and its flags
LEAVES = {
    tuple(name.split()): {flag for action in sub._actions for flag in action.option_strings}
    for name, _, sub in _subcommands(build_parser())
}


@pytest.mark.parametrize("command", LEAVES, ids=" ".join)
def test_every_command_has_its_help(capsys, command):
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: trifinger-hrl {' '.join(command)} ")


def test_building_the_parser_imports_no_extra():
    """The robot's core install has none of them: the parser must not need one."""
    code = (
        "import sys; from trifinger_hrl.cli import build_parser; build_parser(); "
        f"print(sorted(m for m in {tuple(EXTRA_OF_MODULE)!r} if m in sys.modules))"
    )
    done = run(sys.executable, "-c", code)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stderr


def _bad_line(capsys, *argv) -> str:
    """The one stderr line of ``main(argv)``, which must fail on its input."""
    assert main(list(argv)) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


WITH_WORKERS = [command for command, flags in LEAVES.items() if "--workers" in flags]


def test_the_parallel_commands_share_the_workers_flag():
    assert {" ".join(c) for c in WITH_WORKERS} == {
        "evaluate", "robustness", "ablation", "sweep", "train", "bench engine",
        "regrasp-table build",
    }  # fmt: skip


@pytest.mark.parametrize("command", WITH_WORKERS, ids=" ".join)
def test_workers_is_at_least_one_in_every_command(capsys, command):
    line = _bad_line(capsys, *command, "--workers", "0")
    assert line == f"trifinger-hrl {' '.join(command)}: error: --workers must be at least 1, got 0"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["train", "--decisions", "0"], "--decisions must be ≥ 1, got 0"),
        (["train", "--processes", "0"], "--processes must be ≥ 1, got 0"),
        (["train", "--processes", "2", "--backend", "mujoco"], "use --episodes-per-round"),
        (["train", "--episodes-per-round", "2"], "not for --backend pybullet: use --processes"),
        (["sweep", "--episodes-per-round", "0"], "--episodes-per-round must be ≥ 1"),
        (["regrasp-table", "check", "--poses", "0"], "--poses must be ≥ 1"),
        (["bench", "tick", "--ticks", "5"], "--ticks must be at least 100"),
    ],
)
def test_the_renamed_flags_and_the_modes_check_their_input(capsys, tmp_path, argv, needle):
    if argv[0] in ("train", "sweep"):
        argv = [*argv, "--out", str(tmp_path / "x")]
    assert needle in _bad_line(capsys, *argv)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--steps", "5"],
        ["train", "--envs", "2"],
        ["train", "--processes", "2", "--episodes-per-round", "2"],
        ["bench", "--backends"],
        ["capacity", "--report", "report.json"],
        ["regrasp-table", "--check", "2"],
    ],
    ids=" ".join,
)
def test_the_old_flags_and_modes_are_gone(capsys, argv):
    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code == EXIT_BAD_INPUT
    assert "error:" in capsys.readouterr().err


def test_help_lists_commands():
    proc = cli("--help")
    assert proc.returncode == 0
    for name in ("demo", "evaluate", "replay", "bench", "figures"):
        assert name in proc.stdout
    assert os.access(REPO / "evaluate_policy.py", os.X_OK)


def test_run_rejects_bad_input(tmp_path):
    log = tmp_path / "log.npz"
    runner = str(REPO / "run")
    assert_bad_input(
        run(runner, BAD, "--backend", "pybullet", "--log", str(log)), "outside the arena"
    )
    assert_bad_input(
        run(runner, "--backend", "pybullet", "--log", str(log), cwd=tmp_path), "no goal.json"
    )
    (tmp_path / "goal.json").write_text('{"goal": [[0, [0, 0, 0.05]], [0, [0, 0, 0.05]]]}')
    proc = run(runner, "--backend", "pybullet", "--log", str(log), cwd=tmp_path)
    assert_bad_input(proc, "step 1: time 0 is not after")
    proc = run(
        runner,
        "[[0, [0, 0, 0.05]]]",
        "--backend",
        "pybullet",
        "--log",
        str(tmp_path / "x" / "l.npz"),
    )
    assert_bad_input(proc, "folder for the log does not exist")
    assert_bad_input(
        run(runner, "[[0, [0, 0, 0.05]]]", "--action-log", "a.p"), "only for the simulators"
    )
    assert_bad_input(run(runner, "[[0, [0, 0, 0.05]]]", "--log", str(log)), "robot_fingers")
    assert not log.exists()


@pytest.mark.slow
def test_run_sim_writes_a_log_that_plot_log_draws(tmp_path):
    (tmp_path / "goal.json").write_text('{"goal": [[0, [0.0, 0.0, 0.06]]]}')
    proc = run(str(REPO / "run"), "--backend", "pybullet", "--steps", "1200", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "safety interventions:" in proc.stdout and "score:" in proc.stdout
    log = tmp_path / "run_log.npz"
    proc = cli("plot-log", str(log))
    assert proc.returncode == 0, proc.stderr
    assert log.with_suffix(".png").stat().st_size > 10_000
    not_a_log = tmp_path / "other.npz"
    import numpy as np

    np.savez(not_a_log, x=np.zeros(3))
    assert_bad_input(cli("plot-log", str(not_a_log)), "is not a tick log")
    assert_bad_input(cli("plot-log", str(tmp_path / "missing.npz")), "log not found")


@pytest.mark.slow
@pytest.mark.xdist_group("ray")  # two Ray workers
def test_ablation_smoke(tmp_path):
    out = tmp_path / "ablation"
    proc = cli(
        "ablation", "--n", "1", "--steps", "600", "--no-replay", "--workers", "2",
        "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((out / "ablation.json").read_text())
    assert [(r["variant"], r["dynamics"]) for r in rows] == [
        (variant, dynamics)
        for variant in ("TP", "TP+CP", "TP+CP+DR")
        for dynamics in ("nominal", "perturbed")
    ]
    for row in rows:
        assert row["score"]["n"] == 1 and row["score"]["mean"] < 0
        assert 0.0 < row["paper_reward"]["mean"] <= 0.6  # at most 0.001 per tick
    assert rows[-1]["policy"] == resolve_policy_name("default")  # TP+CP+DR is the default
    reports = {
        name: json.loads((out / name / "report.json").read_text())
        for name in ("TP_nominal", "TP_perturbed", "TP+CP+DR_perturbed")
    }
    assert reports["TP_perturbed"]["dynamics"] == "perturbed"
    assert reports["TP_nominal"]["episodes"][0]["seed"] == 0
    assert (out / "ablation.png").stat().st_size > 10_000
    assert (out / "training_curves.png").stat().st_size > 10_000
    assert "| TP+CP+DR | perturbed |" in (out / "ablation.md").read_text()
    # a second identical call reuses every finished run; a different length does not
    again = cli(
        "ablation", "--n", "1", "--steps", "600", "--no-replay", "--out", str(out),
    )  # fmt: skip
    assert again.returncode == 0 and again.stdout.count("reusing") == 6, again.stdout
    assert json.loads((out / "ablation.json").read_text()) == rows
