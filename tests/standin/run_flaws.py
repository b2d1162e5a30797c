"""What each real-robot flaw costs: ``./run`` against the stand-in frontend, one flaw at a time.

    python tests/standin/run_flaws.py [--seed 7] [--out standin_flaws] [--workers 2]

Runs the whole episode of ``sample_trajectory(seed)`` through ``./run`` (the real
backend, so the real safety settings) once clean, once per flaw of
``robot_fingers.FLAWS`` and once with all of them, and scores each run on the
simulator's own flawless camera pose, as the official replay would. Writes
``flaws.md`` and ``flaws.json`` in ``--out``. ``make standin`` runs it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

STANDIN = Path(__file__).resolve().parent
REPO = STANDIN.parents[1]
sys.path.insert(0, str(STANDIN))
from robot_fingers import FLAWS  # noqa: E402

from trifinger_hrl.task import episode_score, sample_trajectory  # noqa: E402

CASES = {"clean": "", **{flaw: flaw for flaw in FLAWS}, "all four": ",".join(FLAWS)}


def run_case(name: str, flaws: str, trajectory_json: str, seed: int, out: Path, policy: str):
    """One ``./run`` episode; returns its drops, interventions and true positions."""
    stem = name.replace(" ", "_")
    true_poses = out / f"{stem}_true.npy"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(STANDIN), env.get("PYTHONPATH", "")])
    env.update(
        TRIFINGER_STANDIN_FLAWS=flaws,
        TRIFINGER_STANDIN_SEED=str(seed),
        TRIFINGER_STANDIN_TRUE_POSES=str(true_poses),
    )
    command = [str(REPO / "run"), trajectory_json, "--log", str(out / f"{stem}.npz")]
    proc = subprocess.run(
        [*command, "--policy", policy], env=env, capture_output=True, text=True, check=False
    )
    (out / f"{stem}.log").write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        raise RuntimeError(f"./run failed for {name!r} (see {out / stem}.log)")
    drops = int(re.search(r"^drops: (\d+)", proc.stdout, re.M).group(1))
    interventions = re.search(r"^safety interventions: (.*)$", proc.stdout, re.M).group(1)
    return drops, interventions, np.load(true_poses)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7, help="trajectory and flaw seed")
    parser.add_argument("--out", default="standin_flaws", help="output folder")
    parser.add_argument("--workers", type=int, default=2, help="episodes at once")
    parser.add_argument("--policy", default="default", help="policy name for ./run")
    parser.add_argument(
        "--cases", default=",".join(CASES), help=f"comma-separated subset of: {', '.join(CASES)}"
    )
    args = parser.parse_args(argv)
    cases = [case.strip() for case in args.cases.split(",")]
    unknown = [case for case in cases if case not in CASES]
    if unknown or "clean" not in cases:
        parser.error(f"--cases must include 'clean' and name only: {', '.join(CASES)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trajectory = sample_trajectory(args.seed)
    with ThreadPoolExecutor(args.workers) as pool:
        futures = {
            name: pool.submit(
                run_case, name, flaws, trajectory.to_json(), args.seed, out, args.policy
            )
            for name, flaws in CASES.items()
            if name in cases
        }
        rows = []
        for name, future in futures.items():
            drops, interventions, positions = future.result()
            score = episode_score(trajectory, positions)
            rows.append(
                {"case": name, "score": score, "drops": drops, "interventions": interventions}
            )
            print(f"{name:>10}: score {score:9.1f}  drops {drops}  safety: {interventions}")
    clean = rows[0]["score"]
    lines = [
        f"`python tests/standin/run_flaws.py --seed {args.seed}` (policy `{args.policy}`)",
        "",
        "| flaw | score | cost over clean | drops | safety interventions |",
        "|---|---:|---:|---:|---|",
    ]
    for row in rows:
        extra = clean - row["score"]
        lines.append(
            f"| {row['case']} | {row['score']:.0f} | {extra:.0f} | {row['drops']} "
            f"| {row['interventions']} |"
        )
    (out / "flaws.md").write_text("\n".join(lines) + "\n")
    (out / "flaws.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(f"written: {out / 'flaws.md'}, flaws.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
