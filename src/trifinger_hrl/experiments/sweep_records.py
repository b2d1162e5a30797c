"""A sweep's store: its plan and one small record per finished trial, in a folder that
can live in the repository (``results/sweep/<plan>/``) and be committed as it grows.

::

    <out>/plan.json                 the plan's settings and the commit of the code that runs it
    <out>/<trial>/record.json       settings, commit, per-episode scores, drops, wall times
    <out>/<trial>/planner.npz       the trained planner (numpy actor), absent for TP

Nothing else of a trial is kept here: its training checkpoint, logs and evaluation
reports live in a separate work folder and can be thrown away once the record exists.
A record is read back only when it is whole and belongs to the plan: otherwise
``DamagedRecordError`` names it, in one line.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.evaluation.dynamics import DYNAMICS
from trifinger_hrl.experiments.sweep_plan import SweepError, SweepPlan

RECORD_FORMAT = 1
PLAN_FILE = "plan.json"
RECORD_FILE = "record.json"
PLANNER_FILE = "planner.npz"


class DamagedRecordError(SweepError):
    """A record that cannot be read, or that does not fit its plan."""


@dataclass(frozen=True)
class EvaluationRecord:
    """One trial's episodes on one evaluation set."""

    dynamics: str  # "nominal" or "perturbed"
    policy: str  # the policy name as evaluated
    trajectory_seeds: tuple[int, ...]
    scores: tuple[float, ...]  # official score per episode
    drops: tuple[int, ...]  # drops per episode
    episode_wall_s: tuple[float, ...]  # each episode's loop [s] (batched: its share)
    wall_s: float  # the whole set [s]

    @classmethod
    def of_episodes(
        cls, dynamics: str, policy: str, episodes: list[dict], wall_s: float
    ) -> EvaluationRecord:
        """The record of ``evaluate``'s episodes (its report's dicts), in their order."""
        return cls(
            dynamics=dynamics,
            policy=policy,
            trajectory_seeds=tuple(int(e["seed"]) for e in episodes),
            scores=tuple(float(e["score"]) for e in episodes),
            drops=tuple(int(e["drops"]) for e in episodes),
            episode_wall_s=tuple(float(e["wall_s"]) for e in episodes),
            wall_s=float(wall_s),
        )

    @classmethod
    def from_dict(cls, data: dict) -> EvaluationRecord:
        """The record as JSON read it back (its lists as tuples)."""
        per_episode = ("trajectory_seeds", "scores", "drops", "episode_wall_s")
        return cls(**{**data, **{k: tuple(data[k]) for k in per_episode}})


@dataclass(frozen=True)
class TrialRecord:
    """One variant trained with one seed (TP: no seed, no training) and evaluated."""

    variant: str
    seed: int | None
    code_commit: str
    plan: dict  # the SweepPlan's fields
    training: dict | None  # resolved training options and randomization ranges; None for TP
    train_wall_s: float  # training's own wall time [s] (its checkpoint's total)
    planner_sha256: str | None  # of planner.npz beside the record; None for TP
    evaluations: tuple[EvaluationRecord, ...]

    @property
    def name(self) -> str:
        return trial_name(self.variant, self.seed)

    def evaluation(self, dynamics: str) -> EvaluationRecord:
        return next(e for e in self.evaluations if e.dynamics == dynamics)


def trial_name(variant: str, seed: int | None) -> str:
    return variant if seed is None else f"{variant}_seed{seed}"


def plan_fields(plan: SweepPlan) -> dict:
    """The plan as JSON would read it back (tuples become lists)."""
    return json.loads(json.dumps(asdict(plan)))


def claim_plan(out_dir: Path, plan: SweepPlan, commit: str) -> None:
    """Write ``plan.json``, or check that the folder holds the same plan run by the
    same code; raises ``SweepError`` otherwise."""
    path = out_dir / PLAN_FILE
    if path.is_file():
        recorded_plan, recorded_commit = read_plan(out_dir)
        if plan_fields(recorded_plan) != plan_fields(plan):
            raise SweepError(
                f"{out_dir} holds a sweep with another plan ({path}); "
                "rerun it with the same options to resume, or choose another --out"
            )
        if recorded_commit != commit:
            raise SweepError(
                f"{out_dir}'s plan runs on the code of commit {recorded_commit}, this is "
                f"{commit}; resume it from a worktree at that commit "
                f"(git worktree add ../sweep-code {recorded_commit.split('+')[0]})"
            )
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"plan": plan_fields(plan), "code_commit": commit}, indent=1)
    write_text_atomic(path, text + "\n")


def read_plan(out_dir: Path) -> tuple[SweepPlan, str]:
    """The plan in ``out_dir/plan.json`` and the commit it runs on."""
    path = Path(out_dir) / PLAN_FILE
    if not path.is_file():
        raise SweepError(f"{out_dir} holds no sweep: {path} does not exist")
    try:
        data = json.loads(path.read_text())
        fields = data["plan"]
        plan = SweepPlan(
            **{**fields, "variants": tuple(fields["variants"]), "seeds": tuple(fields["seeds"])}
        )
        commit = str(data["code_commit"])
    except (ValueError, KeyError, TypeError) as err:
        raise DamagedRecordError(f"damaged sweep plan {path}: {err}") from None
    return plan, commit


def write_record(out_dir: Path, record: TrialRecord, planner: Path | None) -> Path:
    """The record's folder, written whole into a temporary folder and then renamed into
    place, so a reader never sees half a record."""
    final = Path(out_dir) / record.name
    tmp = Path(tempfile.mkdtemp(dir=out_dir, prefix=f".{record.name}."))
    try:
        if planner is not None:
            shutil.copyfile(planner, tmp / PLANNER_FILE)
        (tmp / RECORD_FILE).write_text(
            json.dumps({"format": RECORD_FORMAT, **asdict(record)}, indent=1) + "\n"
        )
        tmp.chmod(0o755)
        if final.exists():
            shutil.rmtree(final)
        tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_record(folder: Path, plan: SweepPlan) -> TrialRecord:
    """The record in ``folder``, checked whole against ``plan``.

    Raises:
        DamagedRecordError: naming the folder, for anything missing or inconsistent.
    """
    folder = Path(folder)
    try:
        data = json.loads((folder / RECORD_FILE).read_text())
        if data.pop("format") != RECORD_FORMAT:
            raise ValueError(f"record format is not {RECORD_FORMAT}")
        evaluations = tuple(EvaluationRecord.from_dict(e) for e in data.pop("evaluations"))
        record = TrialRecord(**data, evaluations=evaluations)
        _check_record(record, folder, plan)
    except (OSError, ValueError, KeyError, TypeError, StopIteration) as err:
        raise DamagedRecordError(f"damaged sweep record {folder}: {err}") from None
    return record


def _check_record(record: TrialRecord, folder: Path, plan: SweepPlan) -> None:
    if record.name != folder.name:
        raise ValueError(f"it is the record of {record.name}")
    if record.plan != plan_fields(plan):
        raise ValueError("it was made for another plan")
    seeds = tuple(range(plan.eval_seed, plan.eval_seed + plan.eval_n))
    if sorted(e.dynamics for e in record.evaluations) != sorted(DYNAMICS):
        raise ValueError(f"it must hold one evaluation per dynamics ({', '.join(DYNAMICS)})")
    for e in record.evaluations:
        lengths = {len(e.scores), len(e.drops), len(e.episode_wall_s)}
        if e.trajectory_seeds != seeds or lengths != {plan.eval_n}:
            raise ValueError(
                f"its {e.dynamics} evaluation is not the plan's {plan.eval_n} episodes"
            )
        if not all(isinstance(s, float) and s == s for s in e.scores):
            raise ValueError(f"its {e.dynamics} scores are not all numbers")
    if (record.training is None) != (record.seed is None):
        raise ValueError("a trained trial needs its training settings, TP none")
    if record.planner_sha256 is not None:
        if file_sha256(folder / PLANNER_FILE) != record.planner_sha256:
            raise ValueError(f"{PLANNER_FILE} does not match the record's checksum")


def read_records(out_dir: Path, plan: SweepPlan) -> dict[tuple[str, int | None], TrialRecord]:
    """Every recorded trial of ``plan`` in ``out_dir`` (a trial with no folder is left out)."""
    records = {}
    for variant, seed in plan.trials():
        folder = Path(out_dir) / trial_name(variant, seed)
        if folder.exists():
            records[variant, seed] = read_record(folder, plan)
    return records


def commit_paths(paths: list[Path], message: str, attempts: int = 30) -> None:
    """``git add`` and commit exactly ``paths`` in their repository, whatever else is
    staged there; retried while another git command holds the index."""
    paths = [Path(p).resolve() for p in paths]
    repo = paths[0].parent
    names = [str(p) for p in paths]
    for attempt in range(attempts):
        add = _run_git(repo, "add", "--", *names)
        if add.returncode == 0:
            done = _run_git(repo, "commit", "-q", "--only", "-m", message, "--", *names)
            if done.returncode == 0 or "nothing" in done.stdout + done.stderr:
                return
            failure = done
        else:
            failure = add
        if "index.lock" not in failure.stderr or attempt == attempts - 1:
            raise SweepError(f"cannot commit {names[0]}: {failure.stderr.strip()}")
        time.sleep(2.0)


def _run_git(repo: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True)
