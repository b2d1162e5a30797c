"""``trifinger-hrl sweep``: trials trained and evaluated, their statistics, and a resume
that trains nothing twice."""

import json

import numpy as np
import pytest

from cli_helpers import assert_bad_input, cli
from trifinger_hrl.evaluation.sweep import TrialResult, bootstrap_interval, run_sweep, sweep_rows
from trifinger_hrl.evaluation.sweep_plan import SweepError, SweepPlan

#: two variants, one training seed, 2 episodes of 2 s, 2 held-back trajectories of 0.5 s
TINY = SweepPlan(
    variants=("TP", "TP+CP+DR-map"),
    seeds=(1,),
    episodes=2,
    envs=2,
    episode_s=2.0,
    gradient_steps=1,
    learning_starts=1,
    batch_size=2,
    eval_n=2,
    eval_seed=5000,
    eval_steps=500,
)


def test_the_bootstrap_interval_holds_the_mean_and_narrows_with_data():
    rng = np.random.default_rng(0)
    few = bootstrap_interval(rng.normal(-2000, 500, (2, 10)))
    many = bootstrap_interval(rng.normal(-2000, 500, (8, 200)))
    assert few.low < few.mean < few.high and many.low < many.mean < many.high
    assert many.high - many.low < (few.high - few.low) / 4
    assert bootstrap_interval(np.full((3, 5), -7.0)) == bootstrap_interval(np.full((3, 5), -7.0))
    assert bootstrap_interval(np.full((3, 5), 2.0)).verdict == "better"


def test_the_difference_against_tp_is_paired_by_trajectory():
    def trial(variant, seed, nominal, perturbed):
        return TrialResult(
            variant, seed, {"nominal": nominal, "perturbed": perturbed},
            {"nominal": (0,) * len(nominal), "perturbed": (1,) * len(perturbed)}, 0.0,
        )  # fmt: skip

    # trajectories differ a lot, the variant beats TP on each by 100 ± 10
    results = [
        trial("TP", None, (-1000.0, -5000.0, -3000.0), (-2000.0, -6000.0, -4000.0)),
        trial("TP+CP", 1, (-890.0, -4900.0, -2910.0), (-2100.0, -6100.0, -4100.0)),
        trial("TP+CP", 2, (-910.0, -4890.0, -2900.0), (-2090.0, -6110.0, -4090.0)),
    ]
    rows = {(r.variant, r.dynamics): r for r in sweep_rows(results)}
    nominal = rows["TP+CP", "nominal"]
    assert nominal.seed_means == pytest.approx({"1": -2900.0, "2": -2900.0})
    assert nominal.against_tp.mean == pytest.approx(100.0)
    assert nominal.against_tp.verdict == "better"  # paired: the trajectories' spread cancels
    assert nominal.pooled.low < -4000.0  # unpaired, the pooled interval is wide
    assert rows["TP+CP", "perturbed"].against_tp.verdict == "worse"
    assert rows["TP", "nominal"].against_tp is None
    assert rows["TP+CP", "perturbed"].drops_per_episode == 1.0


@pytest.mark.slow
def test_a_sweep_trains_evaluates_and_resumes_without_training_again(tmp_path):
    report = run_sweep(TINY, tmp_path, "test", workers=1, progress=False)
    assert [(t.variant, t.seed) for t in report.trials] == [("TP", None), ("TP+CP+DR-map", 1)]
    trained = tmp_path / "TP+CP+DR-map_seed1" / "train"
    state = json.loads((trained / "checkpoint" / "state.json").read_text())
    assert state["episodes"] == 2
    options = json.loads((trained / "options.json").read_text())
    assert options["dr"] and options["dr_ranges"] == "map"
    for trial in report.trials:
        assert all(len(trial.scores[d]) == 2 for d in ("nominal", "perturbed"))
    saved = json.loads((tmp_path / "sweep.json").read_text())
    assert [r["variant"] for r in saved["rows"]] == ["TP", "TP+CP+DR-map"] * 2
    markdown = (tmp_path / "sweep.md").read_text()
    assert "| TP+CP+DR-map | 1: " in markdown and "against TP" in markdown
    assert (tmp_path / "sweep.png").stat().st_size > 10_000

    again = run_sweep(TINY, tmp_path, "test", workers=1, progress=False)
    assert [(t.scores, t.drops) for t in again.trials] == [
        (t.scores, t.drops) for t in report.trials
    ]  # read back: the same scores
    assert again.trials[1].train_wall_s < 1.0  # and no training
    assert json.loads((trained / "checkpoint" / "state.json").read_text()) == state

    with pytest.raises(SweepError, match="another plan"):
        run_sweep(SweepPlan(seeds=(2,)), tmp_path, "test", workers=1, progress=False)


def test_sweep_rejects_bad_plans(tmp_path):
    assert_bad_input(cli("sweep", "--variants", "TP+CP", "--out", str(tmp_path)), "include TP")
    assert_bad_input(cli("sweep", "--seeds", "a,b", "--out", str(tmp_path)), "--seeds")
    assert_bad_input(cli("sweep", "--episodes", "0", "--out", str(tmp_path)), "must be ≥ 1")
