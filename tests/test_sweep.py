"""``trifinger-hrl sweep``: trials kept as records that a resumed sweep reads back, records
of other code or damaged ones refused, and the table's bootstrap statistics."""

import shutil
import subprocess

import numpy as np
import pytest

from cli_helpers import assert_bad_input, cli
from trifinger_hrl.experiments import sweep
from trifinger_hrl.experiments.sweep import run_sweep
from trifinger_hrl.experiments.sweep_plan import SweepError, SweepPlan
from trifinger_hrl.experiments.sweep_records import (
    DamagedRecordError,
    EvaluationRecord,
    TrialRecord,
    plan_fields,
    read_records,
)
from trifinger_hrl.experiments.sweep_report import (
    build_report,
    comparisons,
    mean_interval,
    variant_rows,
)

#: TP and one trained variant, one seed: 2 episodes of 2 s, 2 held-back trajectories of 0.5 s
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
TRAINED = "TP+CP+DR-map_seed1"


def _git(repo, *args):
    return subprocess.run(
        ["git", "-C", str(repo), *args], capture_output=True, text=True, check=True
    ).stdout


def _table(report):
    """What the table says, without the run's own command and wall times."""
    return report.recorded, report.missing, report.rows, report.comparisons


@pytest.fixture(scope="module")
def unbroken(tmp_path_factory):
    """The TINY sweep run once, end to end."""
    out = tmp_path_factory.mktemp("unbroken") / "tiny"
    work = tmp_path_factory.mktemp("unbroken_work")
    report = run_sweep(TINY, out, "test", work_dir=work, workers=1, progress=False)
    return out, report


@pytest.mark.slow
def test_the_unbroken_sweep_records_every_trial(unbroken):
    out, report = unbroken
    assert report.recorded == ["TP", TRAINED] and report.missing == []
    records = read_records(out, TINY)
    trained = records["TP+CP+DR-map", 1]
    assert trained.training["dr"] and trained.training["dr_ranges"] == "map"
    assert trained.training["episodes"] == 2 and trained.train_wall_s > 0
    assert (out / TRAINED / "planner.npz").stat().st_size > 1000
    assert not (out / "TP" / "planner.npz").exists() and records["TP", None].training is None
    for record in records.values():
        assert [e.dynamics for e in record.evaluations] == ["nominal", "perturbed"]
        assert all(e.trajectory_seeds == (5000, 5001) for e in record.evaluations)
    # nothing of the run but the records and the table lives in the records folder
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["plan.json", "TP", TRAINED, "sweep.md", "sweep.json", "sweep.png"]
    )
    assert sorted(p.name for p in (out / TRAINED).iterdir()) == ["planner.npz", "record.json"]
    markdown = (out / "sweep.md").read_text()
    assert f"| {TINY.variants[1]} | 1: " in markdown and "TP+CP+DR-map − TP" in markdown


@pytest.mark.slow
def test_a_sweep_stopped_half_way_resumes_from_its_committed_records(
    unbroken, tmp_path, monkeypatch
):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    _git(repo, "config", "user.email", "test@example.com")
    _git(repo, "config", "user.name", "test")
    out, work = repo / "results" / "tiny", tmp_path / "work"
    real_trial = sweep.run_trial

    def stopped_after_tp(plan, variant, *args):
        if variant != "TP":
            raise KeyboardInterrupt  # the machine goes away during the second trial
        return real_trial(plan, variant, *args)

    monkeypatch.setattr(sweep, "run_trial", stopped_after_tp)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(TINY, out, "test", work_dir=work, workers=1, progress=False, commit=True)
    assert _git(repo, "log", "--format=%s").splitlines() == [
        "results: sweep tiny: TP",
        "results: sweep tiny: the plan",
    ]
    # a fresh clone of the repository, without the work folder, resumes it
    monkeypatch.setattr(sweep, "run_trial", real_trial)
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
    _git(clone, "config", "user.email", "test@example.com")
    _git(clone, "config", "user.name", "test")
    resumed = run_sweep(
        TINY, clone / "results" / "tiny", "test", work_dir=tmp_path / "work2", workers=1,
        progress=False, commit=True,
    )  # fmt: skip
    assert _table(resumed) == _table(unbroken[1])
    assert _git(clone, "log", "-1", "--format=%s").strip() == f"results: sweep tiny: {TRAINED}"
    assert not (tmp_path / "work2" / "TP").exists()  # TP was not run again
    assert _git(clone, "status", "--porcelain", "--", f"results/tiny/{TRAINED}") == ""


@pytest.mark.slow
def test_report_rebuilds_the_table_from_the_records_alone(unbroken, tmp_path):
    out = tmp_path / "tiny"
    shutil.copytree(unbroken[0], out)
    (out / "sweep.md").unlink()
    done = cli("sweep", "--report", "--out", str(out), "--work", str(tmp_path / "work"))
    assert done.returncode == 0, done.stderr
    assert "recorded: 2  missing: 0" in done.stdout
    assert _table(build_report(out, "test")) == _table(unbroken[1])
    assert (out / "sweep.md").is_file() and not (tmp_path / "work").exists()


@pytest.mark.slow
def test_a_record_of_other_code_is_reported_not_reused(unbroken, tmp_path):
    out = tmp_path / "tiny"
    shutil.copytree(unbroken[0], out)
    path = out / "TP" / "record.json"
    path.write_text(path.read_text().replace(unbroken[1].code_commit, "0" * 40))
    with pytest.raises(SweepError, match="TP was made by the code of 0000000000"):
        run_sweep(TINY, out, "test", work_dir=tmp_path / "work", workers=1, progress=False)
    report = build_report(out, "test")
    assert report.recorded == [TRAINED] and report.missing == ["TP"]
    assert report.foreign == [f"TP (code {'0' * 40})"]
    done = cli("sweep", "--report", "--out", str(out))
    assert done.returncode == 0 and "Left out, made by other code" in done.stdout


@pytest.mark.slow
@pytest.mark.parametrize(
    "damage, needle",
    [
        (lambda f: (f / "record.json").write_text('{"format": 1, "variant"'), "Expecting"),
        (lambda f: (f / "planner.npz").write_bytes(b"not a planner"), "checksum"),
        (lambda f: (f / "record.json").unlink(), "No such file"),
    ],
)
def test_a_damaged_record_is_refused_in_one_line_that_names_it(unbroken, tmp_path, damage, needle):
    out = tmp_path / "tiny"
    shutil.copytree(unbroken[0], out)
    damage(out / TRAINED)
    done = cli("sweep", "--report", "--out", str(out))
    assert_bad_input(done, f"damaged sweep record {out / TRAINED}")
    assert needle in done.stderr
    with pytest.raises(DamagedRecordError, match=needle):  # nothing runs over it
        run_sweep(TINY, out, "test", work_dir=tmp_path / "work", workers=1, progress=False)
    assert not (tmp_path / "work").exists()


def test_sweep_rejects_bad_plans(tmp_path):
    assert_bad_input(cli("sweep", "--variants", "TP+CP", "--out", str(tmp_path)), "include TP")
    assert_bad_input(cli("sweep", "--seeds", "a,b", "--out", str(tmp_path)), "--seeds")
    assert_bad_input(cli("sweep", "--episodes", "0", "--out", str(tmp_path)), "must be ≥ 1")
    assert_bad_input(cli("sweep", "--report", "--out", str(tmp_path)), "holds no sweep")


def test_the_interval_agrees_with_a_direct_percentile_bootstrap():
    sample = np.random.default_rng(7).normal(-2000.0, 500.0, 64)
    interval = mean_interval(sample)
    resampled = sample[np.random.default_rng(8).integers(0, 64, (200_000, 64))].mean(axis=1)
    low, high = np.percentile(resampled, [2.5, 97.5])
    width = high - low
    assert interval.mean == pytest.approx(sample.mean())
    assert interval.standard_error == pytest.approx(sample.std(ddof=1) / 8.0)
    assert interval.low == pytest.approx(low, abs=0.03 * width)
    assert interval.high == pytest.approx(high, abs=0.03 * width)
    assert width == pytest.approx(2 * 1.96 * interval.standard_error, rel=0.1)
    assert mean_interval(np.full(5, -7.0)) == mean_interval(np.full(5, -7.0))
    assert mean_interval(np.full(5, 2.0)).verdict == "better"


def _record(variant, seed, nominal, perturbed):
    def evaluation(dynamics, scores, drops):
        n = len(scores)
        return EvaluationRecord(dynamics, "x", tuple(range(n)), scores, (drops,) * n,
                                (1.0,) * n, float(n))  # fmt: skip

    return TrialRecord(
        variant, seed, "abc", plan_fields(TINY), None if seed is None else {}, 0.0, None,
        (evaluation("nominal", nominal, 0), evaluation("perturbed", perturbed, 1)),
    )  # fmt: skip


def test_differences_are_paired_by_trajectory_and_seeds_replicate():
    # the trajectories differ a lot; the variant beats TP on each by 100 ± 10
    records = [
        _record("TP", None, (-1000.0, -5000.0, -3000.0), (-2000.0, -6000.0, -4000.0)),
        _record("TP+CP", 1, (-890.0, -4900.0, -2910.0), (-2100.0, -6100.0, -4100.0)),
        _record("TP+CP", 2, (-910.0, -4890.0, -2900.0), (-2090.0, -6110.0, -4090.0)),
    ]
    rows = {(r.variant, r.dynamics): r for r in variant_rows(records)}
    nominal = rows["TP+CP", "nominal"]
    assert {s: m.mean for s, m in nominal.seed_means.items()} == pytest.approx(
        {"1": -2900.0, "2": -2900.0}
    )
    assert nominal.seed_spread == pytest.approx(0.0, abs=1e-9)
    assert nominal.pooled.low < -4000.0  # unpaired, the pooled interval is wide
    assert rows["TP+CP", "perturbed"].drops_per_episode == 1.0
    diffs = {(c.variant, c.against, c.dynamics): c.difference for c in comparisons(records)}
    assert set(diffs) == {("TP+CP", "TP", "nominal"), ("TP+CP", "TP", "perturbed")}
    assert diffs["TP+CP", "TP", "nominal"].mean == pytest.approx(100.0)
    assert diffs["TP+CP", "TP", "nominal"].verdict == "better"  # the spread cancels
    assert diffs["TP+CP", "TP", "perturbed"].verdict == "worse"
    halves = {(c.variant, c.dynamics): c.halves for c in comparisons(records)}
    first, second = halves["TP+CP", "nominal"]  # trajectories (0, 1) and (2,)
    assert first.mean == pytest.approx((100.0 + 105.0) / 2) and second.mean == pytest.approx(95.0)


def _incumbent(nominal, perturbed):
    from trifinger_hrl.experiments.sweep_default import Incumbent

    record = _record("TP", None, nominal, perturbed)
    return Incumbent("sac-mujoco-300", record.evaluations)


def test_the_finalist_is_the_best_perturbed_of_those_near_the_best_nominal():
    from trifinger_hrl.experiments.sweep_default import read_finalist

    incumbent = _incumbent((-1000.0, -2000.0, -3000.0), (-3000.0, -3000.0, -3000.0))
    records = [
        # 100 behind the incumbent on every trajectory: s.e. 0, so it is out
        _record("TP+CP", 1, (-1100.0, -2100.0, -3100.0), (-1000.0, -1000.0, -1000.0)),
        # behind by 0, 200, -50 (mean 50, s.e. 76): within 2 s.e., kept
        _record("TP+CP", 2, (-1000.0, -2200.0, -2950.0), (-2000.0, -2000.0, -2000.0)),
        _record("TP", None, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),  # TP is no candidate
    ]
    reading = read_finalist(records, incumbent)
    rows = {r.name: r for r in reading.rows}
    assert set(rows) == {"sac-mujoco-300", "TP+CP_seed1", "TP+CP_seed2"}
    assert reading.best_nominal == "sac-mujoco-300"
    assert not rows["TP+CP_seed1"].kept and rows["TP+CP_seed1"].behind_best == pytest.approx(100)
    assert rows["TP+CP_seed2"].kept and rows["TP+CP_seed2"].behind_best == pytest.approx(50)
    se = np.std([0, 200, -50], ddof=1) / 3**0.5
    assert rows["TP+CP_seed2"].behind_best_se == pytest.approx(se)
    assert reading.finalist == "TP+CP_seed2" and not reading.incumbent_stays
    # the incumbent is the finalist where it is also the best perturbed of those kept
    best = _incumbent((-1000.0, -2000.0, -3000.0), (-1500.0, -1500.0, -1500.0))
    assert read_finalist(records, best).incumbent_stays


def test_the_incumbent_must_be_the_plans_evaluation(tmp_path):
    import json

    from trifinger_hrl.experiments.sweep_default import (
        incumbent_from_reports,
        read_incumbent,
        write_incumbent,
    )

    def report(dynamics, seeds, steps=500, backend="mujoco"):
        episodes = [{"seed": s, "score": -1.0 * s, "drops": 0, "wall_s": 1.0, "steps": steps}
                    for s in seeds]  # fmt: skip
        path = tmp_path / f"{dynamics}_{len(seeds)}_{steps}_{backend}.json"
        fields = {"policy": "sac-mujoco-300", "dynamics": dynamics, "backend": backend}
        path.write_text(json.dumps({**fields, "wall_s": 2.0, "episodes": episodes}))
        return path

    good = [report("nominal", (5001, 5000)), report("perturbed", (5000, 5001))]
    incumbent = incumbent_from_reports(good, TINY)
    assert incumbent.evaluation("nominal").trajectory_seeds == (5000, 5001)
    write_incumbent(tmp_path, incumbent)
    assert read_incumbent(tmp_path) == incumbent
    for bad, needle in (
        ([good[0], report("perturbed", (5000,))], "not the plan's evaluation"),
        ([good[0], report("perturbed", (5000, 5001), steps=400)], "not the plan's evaluation"),
        ([good[0], report("perturbed", (5000, 5001), backend="pybullet")], "not the plan's"),
        ([good[0], good[0]], "one report per dynamics"),
        ([good[0], tmp_path / "missing.json"], "missing.json is not an evaluate report"),
    ):
        with pytest.raises(SweepError, match=needle):
            incumbent_from_reports(bad, TINY)
    (tmp_path / "incumbent.json").write_text("{")
    with pytest.raises(SweepError, match="damaged"):
        read_incumbent(tmp_path)
