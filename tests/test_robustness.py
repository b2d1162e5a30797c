"""The robustness map and the arena map: grid checks, a tiny grid, resumes, the noise σ."""

import dataclasses
import json

import numpy as np
import pytest

from cli_helpers import assert_bad_input, cli
from trifinger_hrl import robot
from trifinger_hrl.diagnostics.arena_map import arena_map
from trifinger_hrl.evaluation.analysis import segment_records
from trifinger_hrl.evaluation.evaluate import make_episode_platform
from trifinger_hrl.evaluation.report import ReportError, load_episodes
from trifinger_hrl.experiments.robustness import (
    FRICTION_SCALES,
    MASS_SCALES,
    NOISE_MM,
    GridCell,
    GridError,
    RobustnessGrid,
    parse_values,
    run_robustness,
)
from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.runtime.results import EpisodeTrace
from trifinger_hrl.task import parse_trajectory

# Two cells, one trajectory, 1500 steps on MuJoCo: a few seconds.
TINY = RobustnessGrid(
    policy="heuristic",
    n=1,
    n_steps=1500,
    mass_scales=(1.0, 1.8),
    friction_scales=(0.5,),
    noise_mm=(4.0,),
)
TINY_ARGS = (
    "--policy", "heuristic", "--n", "1", "--steps", "1500", "--mass", "1,1.8",
    "--friction", "0.5", "--noise-mm", "4", "--workers", "1",
)  # fmt: skip


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    return out, run_robustness(TINY, out, workers=1, progress=False)


def test_grid_values_are_parsed_and_checked():
    assert parse_values("0.6,1.0, 1.4", "--mass") == (0.6, 1.0, 1.4)
    grid = RobustnessGrid()
    assert (grid.mass_scales, grid.friction_scales, grid.noise_mm) == (
        MASS_SCALES,
        FRICTION_SCALES,
        NOISE_MM,
    )
    assert len(grid.cells()) == 4 * 3 * 3 and grid.backend == "mujoco"
    assert RobustnessGrid(noise_mm=(0.0, 49.9)).noise_mm == (0.0, 49.9)
    with pytest.raises(GridError, match="--friction: 'x' is not a number"):
        parse_values("0.5,x", "--friction")
    for kwargs, needle in [
        ({"mass_scales": (0.0, 1.0)}, "--mass: every cube mass scale must be > 0, got 0"),
        ({"mass_scales": (float("nan"),)}, "--mass"),
        ({"friction_scales": (-0.5,)}, "--friction: every cube friction scale must be > 0"),
        ({"noise_mm": (50.0,)}, "--noise-mm: every noise σ [mm] must be ≥ 0 and < 50, got 50"),
        ({"noise_mm": (-1.0,)}, "--noise-mm"),
        ({"noise_mm": (2.0, 2.0)}, "repeat"),
        ({"friction_scales": ()}, "at least one"),
        ({"n": 0}, "--n: need at least 1"),
        ({"n_steps": 0}, "--steps"),
        ({"backend": "gazebo"}, "unknown 'gazebo'"),
    ]:
        with pytest.raises(GridError, match=None) as err:
            RobustnessGrid(**kwargs)
        assert needle in str(err.value)


def test_a_cell_is_its_dynamics_sample():
    cell = GridCell(mass_scale=1.4, friction_scale=0.75, noise_mm=2.0)
    sample = cell.sample(3)
    assert sample.cube_mass_kg == pytest.approx(0.094 * 1.4)
    assert sample.cube_friction == pytest.approx(0.75)
    assert sample.tip_friction == 0.5 and sample.joint_damping_Nms_per_rad == 0.0
    assert sample.latency_steps == 0 and sample.camera_delay_steps == 90
    assert sample.position_noise_std_m == pytest.approx(0.002)
    # the noise seed: fixed by (trajectory seed, cell), different for another of either
    assert cell.sample(3) == sample
    assert cell.sample(4).noise_seed != sample.noise_seed
    assert dataclasses.replace(cell, mass_scale=1.8).sample(3).noise_seed != sample.noise_seed
    assert cell.name == "mass1.4_friction0.75_noise2mm"


def test_the_noise_in_a_cell_has_its_sigma():
    sigma_m = 0.004
    cell = GridCell(1.0, 1.0, sigma_m * 1000)
    platform = make_episode_platform(cell.sample(0), 0, "mujoco", keep_action_log=False)
    assert platform.sample.position_noise_std_m == sigma_m
    hold = to_platform_action(platform, JointCommand.hold())
    draws = {}
    for _ in range(6000):
        t = platform.append_desired_action(hold)
        seen = platform.get_camera_observation(t).filtered_object_pose.position
        true = platform.get_true_camera_observation(t)
        draws[true.cameras[0].timestamp] = seen - true.filtered_object_pose.position
    offsets = np.array(list(draws.values()))  # one per camera frame, (frames, 3)
    assert len(offsets) >= 59
    assert abs(offsets.std() / sigma_m - 1.0) < 0.25  # ~180 values: a 4-sigma band
    assert np.mean(np.abs(offsets) > sigma_m) > 0.15  # unclipped (N(0, σ²): ~32 % beyond σ)


def test_segment_records_split_the_cost_by_goal():
    trajectory = parse_trajectory(
        [[0, [0.0, 0.0, 0.05]], [3000, [0.05, 0.0, 0.08]], [5000, [0.0, -0.1, 0.04]]]
    )
    n = 6000
    cost = np.linspace(0.0, 1.0, n)
    drop_s = [3.5]  # a drop while goal 1 is active
    zeros = np.zeros((n, 3))
    segments = segment_records(EpisodeTrace(zeros, zeros, cost), trajectory, drop_s)
    assert [s.goal_index for s in segments] == [0, 1, 2]
    assert [s.steps for s in segments] == [3000, 2000, 1000]
    assert sum(s.cost for s in segments) == pytest.approx(cost.sum())
    assert segments[1].cost == pytest.approx(cost[3000:5000].sum())
    assert [s.drops for s in segments] == [0, 1, 0]
    assert [s.previous_goal_z_m for s in segments] == [None, 0.05, 0.08]
    assert segments[2].goal_radius_m == pytest.approx(0.1)
    short = segment_records(EpisodeTrace(zeros[:100], zeros[:100], cost[:100]), trajectory)
    assert len(short) == 1 and short[0].steps == 100 and short[0].drops is None


def test_tiny_grid_writes_its_three_files(tiny_run):
    out, report = tiny_run
    data = json.loads((out / "robustness.json").read_text())
    cells = [(c["mass_scale"], c["friction_scale"], c["noise_mm"]) for c in data["cells"]]
    assert cells == [(1.0, 0.5, 4.0), (1.8, 0.5, 4.0)]
    for cell in data["cells"]:
        assert cell["seeds"] == [0] and len(cell["scores"]) == 1 and cell["mean_score"] < 0
        assert cell["worst_score"] == cell["scores"][0] and cell["score_sem"] is None
        assert cell["position_noise_std_m"] == 0.004
        episode = cell["episodes"][0]
        assert episode["steps"] == 1500 and episode["action_log"] == ""
        assert episode["segments"][0]["goal_index"] == 0
    assert data["cells"][1]["cube_mass_kg"] == pytest.approx(1.8 * robot.CUBE_MASS_KG)
    markdown = (out / "robustness.md").read_text()
    assert "## σ = 4 mm tracking noise" in markdown and "unclipped" in markdown
    assert "| ×1.8 (169 g) |" in markdown and f"`{TINY.command()}`" in markdown
    assert (out / "robustness.png").stat().st_size > 20_000
    assert (out / "cells" / "mass1.8_friction0.5_noise4mm" / "episode_00.png").is_file()
    assert not list(out.glob("cells/*/action_log_*"))


@pytest.mark.slow
def test_a_rerun_resumes_and_a_fresh_run_is_identical(tiny_run, tmp_path):
    out, report = tiny_run
    before = json.loads((out / "robustness.json").read_text())["cells"]
    proc = cli("robustness", *TINY_ARGS, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "(2 reused)" in proc.stdout
    assert json.loads((out / "robustness.json").read_text())["cells"] == before
    again = run_robustness(TINY, tmp_path, workers=1, progress=False, resume=False)
    assert again.reused_episodes == 0
    assert [c.scores for c in again.cells] == [c.scores for c in report.cells]


def test_arena_map_draws_any_report_and_rejects_old_ones(tiny_run, tmp_path):
    out, _ = tiny_run
    png = arena_map([out / "robustness.json"], tmp_path / "arena.png")
    assert png.stat().st_size > 20_000
    # an evaluate-style report.json; one written before segments existed is refused
    episodes = json.loads((out / "robustness.json").read_text())["cells"][0]["episodes"]
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"episodes": episodes}))
    assert len(load_episodes([report])) == 1
    old = tmp_path / "old" / "report.json"
    old.parent.mkdir()
    without_segments = {k: v for k, v in episodes[0].items() if k != "segments"}
    old.write_text(json.dumps({"episodes": [without_segments]}))
    with pytest.raises(ReportError, match="no per-segment records"):
        load_episodes([report, old])
    proc = cli("arena-map", str(report), str(old), "--out", str(tmp_path / "none.png"))
    assert_bad_input(proc, "has no per-segment records")
    assert_bad_input(cli("arena-map", str(tmp_path / "missing.json")), "cannot read")
    assert not (tmp_path / "none.png").exists()


@pytest.mark.parametrize(
    ("flags", "needle"),
    [
        (("--mass", "0,1"), "--mass: every cube mass scale must be > 0"),
        (("--friction", "-1"), "--friction: every cube friction scale must be > 0"),
        (("--noise-mm", "0,50"), "--noise-mm: every noise σ [mm] must be ≥ 0 and < 50"),
        (("--n", "0"), "--n: need at least 1"),
    ],
)
def test_cli_rejects_a_bad_range(tmp_path, flags, needle):
    out = tmp_path / "out"
    assert_bad_input(cli("robustness", *flags, "--out", str(out)), needle)
    assert not out.exists()
