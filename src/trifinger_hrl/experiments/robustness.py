"""The robustness map: the controller's score over cube mass × cube friction × tracking noise.

Every cell of the grid is one ``DynamicsSample``: cube mass 0.094 kg × the mass
scale, cube friction 1.0 × the friction scale, fingertip friction nominal, no
joint damping, no command latency, camera delay 90 steps, and Gaussian tracking
noise ``N(0, σ²)`` per axis added (unclipped) to the cube position of each
camera frame. Each cell runs the same N official trajectories (seeds S … S+N−1),
all cells' episodes as one set of Ray tasks (``evaluate.run_jobs``). No official
replay: it re-simulates nominal PyBullet, so it cannot reproduce perturbed runs.

Writes ``robustness.json``, ``robustness.md`` and the heat maps ``robustness.png``.
Each finished episode is also written at once to
``cells/<cell>/episode_XX.json`` (beside its tracking plot); a re-run in the same
folder with the same settings reuses those files, so an interrupted grid resumes.
"""

from __future__ import annotations

import functools
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.evaluate import EpisodeJob, run_jobs, seeded_trajectories
from trifinger_hrl.evaluation.report import EpisodeReport
from trifinger_hrl.evaluation.stats import standard_error
from trifinger_hrl.parallel import local_workers
from trifinger_hrl.planner.policies import load_policy, policy_config, resolve_policy_name
from trifinger_hrl.platform.factory import SIMULATORS
from trifinger_hrl.platform.randomized import (
    NOMINAL_CUBE_FRICTION,
    NOMINAL_TIP_FRICTION,
    DynamicsSample,
)
from trifinger_hrl.plots.robustness import plot_robustness
from trifinger_hrl.provenance import code_commit

MASS_SCALES = (0.6, 1.0, 1.4, 1.8)  # × robot.CUBE_MASS_KG
FRICTION_SCALES = (0.5, 0.75, 1.0)  # × NOMINAL_CUBE_FRICTION
NOISE_MM = (0.0, 2.0, 4.0)  # σ per axis [mm]
MAX_NOISE_MM = 50.0  # σ must stay below (as DynamicsRanges requires)


class GridError(TrifingerHrlError, ValueError):
    """A robustness grid that cannot be run; the message names the flag."""


def parse_values(text: str, flag: str) -> tuple[float, ...]:
    """``"0.6,1.0,1.4"`` → ``(0.6, 1.0, 1.4)``; a GridError naming ``flag`` otherwise."""
    values = []
    for item in text.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise GridError(f"{flag}: {item.strip()!r} is not a number (in {text!r})") from None
    return tuple(values)


def _check_values(
    values: tuple[float, ...],
    flag: str,
    what: str,
    low: float,
    *,
    high: float = math.inf,
    low_allowed: bool = False,
) -> None:
    """Non-empty, distinct and each ``low < v < high`` (``low ≤ v`` if ``low_allowed``)."""
    if not values:
        raise GridError(f"{flag}: give at least one {what}")
    if len(set(values)) != len(values):
        raise GridError(f"{flag}: {what}s repeat: {', '.join(f'{v:g}' for v in values)}")
    for v in values:
        above = low <= v if low_allowed else low < v
        if not (math.isfinite(v) and above and v < high):
            bounds = f"≥ {low:g}" if low_allowed else f"> {low:g}"
            if math.isfinite(high):
                bounds += f" and < {high:g}"
            raise GridError(f"{flag}: every {what} must be {bounds}, got {v:g}")


@dataclass(frozen=True)
class GridCell:
    """One point of the grid."""

    mass_scale: float  # × 0.094 kg
    friction_scale: float  # × the nominal cube friction 1.0
    noise_mm: float  # σ per axis of the camera's cube position [mm], unclipped

    @property
    def name(self) -> str:
        """Folder name, e.g. ``mass1.4_friction0.75_noise2mm``."""
        return f"mass{self.mass_scale:g}_friction{self.friction_scale:g}_noise{self.noise_mm:g}mm"

    def noise_seed(self, trajectory_seed: int) -> int:
        """Seed of the tracking noise: fixed by (trajectory seed, cell), so re-runs agree."""
        entropy = [trajectory_seed, 0x0B0B]
        entropy += [round(v * 1e6) for v in (self.mass_scale, self.friction_scale, self.noise_mm)]
        return int(np.random.SeedSequence(entropy).generate_state(1)[0] >> 1)

    def sample(self, trajectory_seed: int) -> DynamicsSample:
        """The cell's dynamics for the episode on trajectory ``trajectory_seed``."""
        return DynamicsSample(
            cube_mass_kg=robot.CUBE_MASS_KG * self.mass_scale,
            cube_friction=NOMINAL_CUBE_FRICTION * self.friction_scale,
            tip_friction=NOMINAL_TIP_FRICTION,
            joint_damping_Nms_per_rad=0.0,
            latency_steps=0,
            camera_delay_steps=robot.CAMERA_DELAY_STEPS,
            position_noise_std_m=self.noise_mm / 1000.0,
            noise_seed=self.noise_seed(trajectory_seed),
        )


@dataclass(frozen=True)
class RobustnessGrid:
    """What to run: the policy, the backend, the trajectories and the three axes."""

    policy: str = "default"
    backend: str = "mujoco"
    n: int = 3  # trajectories per cell
    seed: int = 0  # first trajectory seed
    n_steps: int = robot.EPISODE_STEPS
    mass_scales: tuple[float, ...] = MASS_SCALES
    friction_scales: tuple[float, ...] = FRICTION_SCALES
    noise_mm: tuple[float, ...] = NOISE_MM
    settings: tuple[str, ...] = ()  # skill settings (``--set``)

    def __post_init__(self) -> None:
        if self.backend not in SIMULATORS:
            raise GridError(f"--backend: unknown {self.backend!r}; known: {', '.join(SIMULATORS)}")
        if self.n < 1:
            raise GridError(f"--n: need at least 1 trajectory per cell, got {self.n}")
        if self.seed < 0:
            raise GridError(f"--seed: trajectory seeds are ≥ 0, got {self.seed}")
        if not 1 <= self.n_steps <= robot.EPISODE_STEPS:
            raise GridError(f"--steps must be in [1, {robot.EPISODE_STEPS}], got {self.n_steps}")
        _check_values(self.mass_scales, "--mass", "cube mass scale", 0.0)
        _check_values(self.friction_scales, "--friction", "cube friction scale", 0.0)
        _check_values(
            self.noise_mm, "--noise-mm", "noise σ [mm]", 0.0, high=MAX_NOISE_MM, low_allowed=True
        )

    @property
    def seeds(self) -> list[int]:
        return list(range(self.seed, self.seed + self.n))

    def cells(self) -> list[GridCell]:
        """Every cell, by noise level, then mass, then friction."""
        return [
            GridCell(m, f, s)
            for s in self.noise_mm
            for m in self.mass_scales
            for f in self.friction_scales
        ]

    def command(self) -> str:
        """The ``trifinger-hrl`` command line that runs this grid."""

        def values(v: tuple[float, ...]) -> str:
            return ",".join(f"{x:g}" for x in v)

        parts = [
            f"trifinger-hrl robustness --policy {self.policy} --backend {self.backend}",
            f"--n {self.n} --seed {self.seed} --steps {self.n_steps}",
            f"--mass {values(self.mass_scales)} --friction {values(self.friction_scales)}",
            f"--noise-mm {values(self.noise_mm)}",
            *(f"--set {s}" for s in self.settings),
        ]
        return " ".join(parts)


@dataclass(frozen=True)
class CellResult:
    """One cell's episodes and their statistics (scores: official, higher is better)."""

    mass_scale: float
    friction_scale: float
    noise_mm: float
    cube_mass_kg: float
    cube_friction: float
    position_noise_std_m: float
    seeds: tuple[int, ...]
    scores: tuple[float, ...]
    drops: tuple[int, ...]
    mean_score: float
    score_sem: float | None  # standard error of the mean, std (ddof 1) / √N; None for N = 1
    worst_score: float
    drops_per_episode: float
    episodes: tuple[EpisodeReport, ...] = field(repr=False)

    @property
    def cell(self) -> GridCell:
        return GridCell(self.mass_scale, self.friction_scale, self.noise_mm)

    @classmethod
    def of(cls, cell: GridCell, episodes: list[EpisodeReport]) -> CellResult:
        episodes = sorted(episodes, key=lambda e: e.index)
        scores = np.array([e.score for e in episodes])
        sample = cell.sample(0)
        return cls(
            mass_scale=cell.mass_scale,
            friction_scale=cell.friction_scale,
            noise_mm=cell.noise_mm,
            cube_mass_kg=sample.cube_mass_kg,
            cube_friction=sample.cube_friction,
            position_noise_std_m=sample.position_noise_std_m,
            seeds=tuple(e.seed for e in episodes),
            scores=tuple(float(s) for s in scores),
            drops=tuple(e.drops for e in episodes),
            mean_score=float(scores.mean()),
            score_sem=None if len(scores) < 2 else standard_error(scores),
            worst_score=float(scores.min()),
            drops_per_episode=float(np.mean([e.drops for e in episodes])),
            episodes=tuple(episodes),
        )


@dataclass(frozen=True)
class RobustnessReport:
    grid: RobustnessGrid
    command: str
    workers: int
    wall_s: float  # this run (reused episodes cost nothing)
    reused_episodes: int  # episodes read back from an earlier run in the same folder
    cells: tuple[CellResult, ...]

    def cell(self, cell: GridCell) -> CellResult:
        return next(c for c in self.cells if c.cell == cell)

    def write(self, out_dir: str | Path) -> tuple[Path, Path, Path]:
        """``robustness.json``, ``robustness.md`` and ``robustness.png`` in ``out_dir``."""
        out_dir = Path(out_dir)
        json_path = out_dir / "robustness.json"
        write_text_atomic(json_path, json.dumps(asdict(self), indent=1) + "\n")
        md_path = out_dir / "robustness.md"
        write_text_atomic(md_path, robustness_markdown(self))
        cells = [_cells(self, noise) for noise in self.grid.noise_mm]
        return json_path, md_path, plot_robustness(self.grid, cells, out_dir / "robustness.png")


# ---------------------------------------------------------------- running


def _job_key(job: EpisodeJob) -> dict:
    """What decides an episode's result (everything but where its files go, and with the
    policy's resolved configuration), as JSON data.

    The controller's code is not part of it (each stored episode records its commit):
    after changing that, run with ``--fresh``.
    """
    key = asdict(job)
    del key["out_dir"]
    key["policy"] = resolve_policy_name(job.policy)  # "default" follows its alias
    key["config"] = _resolved_config(job.policy, job.settings)
    return json.loads(json.dumps(key))


@functools.lru_cache(maxsize=16)
def _resolved_config(policy: str, settings: tuple[str, ...]) -> dict:
    return policy_config(policy, settings).as_dict()


def _episode_path(job: EpisodeJob) -> Path:
    return Path(job.out_dir) / f"episode_{job.index:02d}.json"


def _finished(job: EpisodeJob) -> EpisodeReport | None:
    """The report an earlier run stored for exactly this job, or None."""
    try:
        stored = json.loads(_episode_path(job).read_text())
        if stored["job"] != _job_key(job):
            return None
        return EpisodeReport.from_dict(stored["report"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _store(job: EpisodeJob, report: EpisodeReport) -> None:
    data = {"job": _job_key(job), "code_commit": code_commit(), "report": asdict(report)}
    write_text_atomic(_episode_path(job), json.dumps(data, indent=1) + "\n")


def grid_jobs(grid: RobustnessGrid, out_dir: Path) -> list[tuple[GridCell, EpisodeJob]]:
    """One job per (cell, trajectory); files go to ``out_dir/cells/<cell name>/``."""
    trajectories = seeded_trajectories(grid.n, grid.seed)
    jobs = []
    for cell in grid.cells():
        folder = out_dir / "cells" / cell.name
        for i, (seed, trajectory) in enumerate(trajectories):
            job = EpisodeJob(
                index=i,
                seed=seed,
                trajectory_json=trajectory.to_json(),
                policy=grid.policy,
                out_dir=str(folder),
                replay=False,
                n_steps=grid.n_steps,
                settings=grid.settings,
                dynamics=cell.sample(seed),
                backend=grid.backend,
                keep_action_log=False,
            )
            jobs.append((cell, job))
    return jobs


def run_robustness(
    grid: RobustnessGrid,
    out_dir: str | Path,
    workers: int | None = None,
    progress: bool = True,
    resume: bool = True,
    address: str | None = None,
) -> RobustnessReport:
    """Run every cell's episodes (reusing finished ones if ``resume``) and write the outputs."""
    load_policy(grid.policy, grid.settings)  # fail fast, before any process starts
    out_dir = Path(out_dir)
    jobs = grid_jobs(grid, out_dir)
    for _, job in jobs:
        Path(job.out_dir).mkdir(parents=True, exist_ok=True)
    reports: dict[GridCell, list[EpisodeReport]] = {cell: [] for cell in grid.cells()}
    todo = []
    for cell, job in jobs:
        report = _finished(job) if resume else None
        if report is None:
            todo.append((cell, job))
        else:
            reports[cell].append(report)
    reused = len(jobs) - len(todo)
    if reused and progress:
        print(f"reusing {reused} finished episodes from {out_dir / 'cells'} (--fresh: run all)")
    workers = local_workers(workers, len(todo))
    cell_of = {job: cell for cell, job in todo}
    start = time.perf_counter()
    for job, report in run_jobs(
        [job for _, job in todo], workers, progress, done_before=reused, address=address
    ):
        _store(job, report)
        reports[cell_of[job]].append(report)
    result = RobustnessReport(
        grid=grid,
        command=grid.command(),
        workers=workers,
        wall_s=time.perf_counter() - start,
        reused_episodes=reused,
        cells=tuple(CellResult.of(cell, reports[cell]) for cell in grid.cells()),
    )
    result.write(out_dir)
    return result


# ---------------------------------------------------------------- markdown


def _cell_text(c: CellResult) -> str:
    sem = "" if c.score_sem is None else f" ± {c.score_sem:.0f}"
    worst = f" (worst {c.worst_score:.0f})" if len(c.scores) > 1 else ""
    return f"**{c.mean_score:.0f}**{sem}{worst}, {c.drops_per_episode:.2g} drops/ep"


def _noise_table(report: RobustnessReport, noise_mm: float) -> list[str]:
    grid = report.grid
    header = "| mass \\ friction | " + " | ".join(f"×{f:g}" for f in grid.friction_scales) + " |"
    lines = [
        f"## σ = {noise_mm:g} mm tracking noise",
        "",
        header,
        "|---|" + "---:|" * len(grid.friction_scales),
    ]
    for m in grid.mass_scales:
        row = [_cell_text(report.cell(GridCell(m, f, noise_mm))) for f in grid.friction_scales]
        grams = robot.CUBE_MASS_KG * m * 1000
        lines.append(f"| ×{m:g} ({grams:.0f} g) | " + " | ".join(row) + " |")
    return [*lines, ""]


def _breaks_summary(report: RobustnessReport) -> list[str]:
    """The worst cells, and the nominal cell for reference if it is in the grid."""
    ranked = sorted(report.cells, key=lambda c: c.mean_score)
    lines = ["Where it breaks (lowest mean score first):", ""]
    for c in ranked[:3]:
        lines.append(
            f"- mass ×{c.mass_scale:g}, friction ×{c.friction_scale:g}, σ {c.noise_mm:g} mm: "
            f"mean {c.mean_score:.0f}, worst {c.worst_score:.0f}, "
            f"{c.drops_per_episode:.2g} drops/ep"
        )
    nominal = [c for c in report.cells if c.cell == GridCell(1.0, 1.0, 0.0)]
    if nominal:
        c = nominal[0]
        lines.append(
            f"- for reference, nominal (×1, ×1, 0 mm): mean {c.mean_score:.0f}, "
            f"{c.drops_per_episode:.2g} drops/ep"
        )
    return [*lines, ""]


def _seed_text(seeds: list[int]) -> str:
    return f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}–{seeds[-1]}"


def robustness_markdown(report: RobustnessReport) -> str:
    grid = report.grid
    seeds = grid.seeds
    lines = [
        f"# Robustness map of policy `{grid.policy}` ({grid.backend})",
        "",
        f"- command: `{report.command}`",
        f"- N = {grid.n} official trajectories per cell ({_seed_text(seeds)}), the same in "
        f"every cell; {grid.n_steps} steps per episode; no official replay",
        f"- each cell: cube mass {robot.CUBE_MASS_KG} kg × mass scale, cube friction "
        f"{NOMINAL_CUBE_FRICTION} × friction scale; fingertip friction {NOMINAL_TIP_FRICTION} "
        f"(nominal), no joint damping, no command latency, camera delay "
        f"{robot.CAMERA_DELAY_STEPS} steps",
        "- tracking noise: N(0, σ²) per axis added to the cube position of every camera "
        "frame, **unclipped**; the policy sees it, the score uses the true pose",
        "- table cells: official score (−Σ cost, higher is better), **mean** ± standard "
        "error over the N episodes (worst episode), and drops per episode",
        f"- {len(report.cells) * grid.n} episodes, {report.reused_episodes} reused from an "
        f"earlier run; workers: {report.workers}, wall time {report.wall_s:.0f} s",
        "",
        *_breaks_summary(report),
    ]
    for noise in grid.noise_mm:
        lines += _noise_table(report, noise)
    lines.append("Heat maps: `robustness.png`; per-episode tracking plots: `cells/<cell>/`.")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- heat maps (plots.robustness)


def _cells(report: RobustnessReport, noise_mm: float) -> list[list[CellResult]]:
    """One noise level's cells: rows mass scales, columns friction scales."""
    grid = report.grid
    return [
        [report.cell(GridCell(m, f, noise_mm)) for f in grid.friction_scales]
        for m in grid.mass_scales
    ]
