"""Two policies on the stand-in robot, paired by trajectory: ``./run`` episodes of each.

    python tests/standin/compare_policies.py --base default --new sac:PLANNER.npz \\
        --seeds 300-303 --flaws dropouts,misdetect,heavy,noise --out standin_compare

Each seed ``s`` runs the whole episode of ``sample_trajectory(s)`` through ``./run`` (the
real backend and its safety settings) against the stand-in frontend, with the flaws
given and flaw seed ``s``, once per policy, and scores it on the simulator's flawless
camera pose, as the official replay would. ``TRIFINGER_STANDIN_LATENCY_STEPS`` in the
environment passes through to the stand-in. Writes ``compare.json`` (per-seed scores
and drops) and ``compare.md`` (the paired difference new − base, mean ± standard error).
``--pool DIR …`` runs nothing and writes the same for the episodes of earlier outputs
together (each folder's ``compare.md`` says which policies and flaws it ran).
``--base-from DIR`` runs only the new policy and pairs it with the base episodes of an
earlier output (the same seeds and flaws; its ``compare.md`` names them): for a policy
whose earlier form can no longer be named, such as ``default`` before a change of its
defaults.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

STANDIN = Path(__file__).resolve().parent
sys.path.insert(0, str(STANDIN))
from run_flaws import run_case  # noqa: E402

from trifinger_hrl.evaluation.stats import standard_error  # noqa: E402
from trifinger_hrl.task import episode_score, sample_trajectory  # noqa: E402


def seed_list(text: str) -> list[int]:
    """``"300-303"`` or ``"300,305"`` as a list of seeds."""
    if "-" in text:
        first, last = (int(x) for x in text.split("-"))
        return list(range(first, last + 1))
    return [int(x) for x in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="default", help="policy name for ./run")
    parser.add_argument("--new", help="policy name for ./run (sac:FILE.npz)")
    parser.add_argument("--seeds", help="trajectory and flaw seeds: A-B or A,B,…")
    parser.add_argument("--flaws", default="", help="comma-separated stand-in flaws")
    parser.add_argument("--out", default="standin_compare", help="output folder")
    parser.add_argument(
        "--base-from", metavar="DIR", help="run only --new: the base episodes of DIR"
    )
    parser.add_argument(
        "--pool", nargs="+", metavar="DIR", help="run nothing: pool earlier outputs' episodes"
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.pool:
        rows = [row for folder in args.pool for row in _read_rows(Path(folder))]
        if len({r["seed"] for r in rows}) != len(rows):
            parser.error("--pool: the folders share trajectory seeds")
        command = f"python tests/standin/compare_policies.py --pool {' '.join(args.pool)}"
    else:
        if args.new is None or args.seeds is None:
            parser.error("--new and --seeds are needed unless --pool is given")
        rows = _run(args, out)
        latency = os.environ.get("TRIFINGER_STANDIN_LATENCY_STEPS")
        prefix = f"TRIFINGER_STANDIN_LATENCY_STEPS={latency} " if latency else ""
        flaws = args.flaws or '""'
        base = f"--base-from {args.base_from}" if args.base_from else f"--base {args.base}"
        command = (
            f"{prefix}python tests/standin/compare_policies.py {base} "
            f"--new {args.new} --seeds {args.seeds} --flaws {flaws}"
        )
    (out / "compare.json").write_text(json.dumps(rows, indent=1) + "\n")
    difference = np.array([r["new"]["score"] - r["base"]["score"] for r in rows])
    lines = [
        f"`{command}`",
        "",
        "| seed | base | new | new − base | drops base / new |",
        "|---:|---:|---:|---:|---|",
        *(
            f"| {r['seed']} | {r['base']['score']:.0f} | {r['new']['score']:.0f} "
            f"| {r['new']['score'] - r['base']['score']:+.0f} "
            f"| {r['base']['drops']} / {r['new']['drops']} |"
            for r in rows
        ),
        "",
        f"new − base, paired: {difference.mean():+.1f} ± {standard_error(difference):.1f} "
        f"(mean ± s.e. of {len(rows)})",
    ]
    (out / "compare.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-1:]))
    print(f"written: {out / 'compare.md'}, compare.json")
    return 0


def _run(args: argparse.Namespace, out: Path) -> list[dict]:
    """One ``./run`` episode per policy and seed; ``compare.json`` is rewritten as it goes."""
    seeds = seed_list(args.seeds)
    earlier = {}
    if args.base_from:
        earlier = {r["seed"]: r["base"] for r in _read_rows(Path(args.base_from))}
        missing = [seed for seed in seeds if seed not in earlier]
        if missing:
            raise SystemExit(f"--base-from: {args.base_from} has no base episode for {missing}")
    sides = (("new", args.new),) if args.base_from else (("base", args.base), ("new", args.new))
    rows = []
    for seed in seeds:
        trajectory = sample_trajectory(seed)
        row = {"seed": seed, **({"base": earlier[seed]} if args.base_from else {})}
        for side, policy in sides:
            name = f"seed{seed}_{side}"
            drops, interventions, positions = run_case(
                name, args.flaws, trajectory.to_json(), seed, out, policy
            )
            row[side] = {"score": episode_score(trajectory, positions), "drops": drops,
                         "interventions": interventions}  # fmt: skip
        rows.append(row)
        print(f"seed {seed}: base {row['base']['score']:9.1f}  new {row['new']['score']:9.1f}")
        (out / "compare.json").write_text(json.dumps(rows, indent=1) + "\n")
    return rows


def _read_rows(folder: Path) -> list[dict]:
    """The episodes of an earlier output folder (its ``compare.md`` names its command)."""
    try:
        return json.loads((folder / "compare.json").read_text())
    except (OSError, ValueError) as err:
        raise SystemExit(f"--pool: cannot read {folder / 'compare.json'}: {err}") from None


if __name__ == "__main__":
    sys.exit(main())
