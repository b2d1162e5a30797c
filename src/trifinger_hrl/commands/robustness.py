"""``trifinger-hrl robustness``: the score map over cube mass × friction × tracking noise."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import add_parallel, add_policy, add_seed, add_steps
from trifinger_hrl.platform.factory import SIMULATORS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy(parser)
    parser.add_argument(
        "--backend",
        choices=SIMULATORS,
        default="mujoco",
        help="simulator (default mujoco, ~3x faster; no replay either way)",
    )
    parser.add_argument("--n", type=int, default=3, help="seeded trajectories per cell (default 3)")
    add_seed(parser)
    add_steps(parser)
    add_parallel(parser)
    parser.add_argument("--out", default="robustness", help="output folder (default robustness/)")
    parser.add_argument(
        "--mass",
        default="0.6,1.0,1.4,1.8",
        help="cube mass scales, × 0.094 kg (default %(default)s)",
    )
    parser.add_argument(
        "--friction", default="0.5,0.75,1.0", help="cube friction scales (default %(default)s)"
    )
    parser.add_argument(
        "--noise-mm",
        default="0,2,4",
        help="tracking noise σ per axis [mm], unclipped Gaussian (default %(default)s)",
    )
    parser.add_argument(
        "--fresh", action="store_true", help="run every episode again, even those already in --out"
    )


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.robustness import (
        RobustnessGrid,
        parse_values,
        run_robustness,
    )

    grid = RobustnessGrid(
        policy=args.policy,
        backend=args.backend,
        n=args.n,
        seed=args.seed,
        n_steps=args.steps,
        mass_scales=parse_values(args.mass, "--mass"),
        friction_scales=parse_values(args.friction, "--friction"),
        noise_mm=parse_values(args.noise_mm, "--noise-mm"),
        settings=tuple(args.set),
    )
    cells = len(grid.cells())
    print(f"robustness: {cells} cells × {grid.n} trajectories, policy '{grid.policy}', "
          f"{grid.backend}, {grid.n_steps} steps")  # fmt: skip
    report = run_robustness(
        grid, args.out, workers=args.workers, resume=not args.fresh, address=args.address
    )
    worst = min(report.cells, key=lambda c: c.mean_score)
    print(f"episodes: {cells * grid.n} ({report.reused_episodes} reused)  "
          f"workers: {report.workers}  wall: {report.wall_s:.0f} s")  # fmt: skip
    print(f"worst cell: mass ×{worst.mass_scale:g}, friction ×{worst.friction_scale:g}, "
          f"σ {worst.noise_mm:g} mm: mean score {worst.mean_score:.1f}")  # fmt: skip
    out = Path(args.out)
    print(f"written: {out / 'robustness.md'}, robustness.json, robustness.png")
    return 0
