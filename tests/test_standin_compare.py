"""``tests/standin/compare_policies.py --base-from``: only the new policy runs, and it is
paired with an earlier output's base episodes (``./run`` replaced by a stub here)."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "standin"))
import compare_policies  # noqa: E402


@pytest.fixture
def earlier(tmp_path):
    folder = tmp_path / "earlier"
    folder.mkdir()
    rows = [
        {
            "seed": seed,
            "base": {"score": -1000.0 - seed, "drops": 1, "interventions": ""},
            "new": {"score": 0.0, "drops": 0, "interventions": ""},
        }  # fmt: skip
        for seed in (300, 301)
    ]
    (folder / "compare.json").write_text(json.dumps(rows))
    return folder


def test_base_from_runs_only_the_new_policy_and_pairs_it(tmp_path, earlier, monkeypatch):
    runs = []

    def fake_run_case(name, flaws, trajectory_json, seed, out, policy):
        runs.append((name, policy))
        return 0, "none", np.zeros((120_000, 3))

    monkeypatch.setattr(compare_policies, "run_case", fake_run_case)
    monkeypatch.setattr(compare_policies, "episode_score", lambda trajectory, positions: -900.0)
    out = tmp_path / "out"
    argv = ["--base-from", str(earlier), "--new", "default", "--seeds", "300-301", "--out"]
    assert compare_policies.main([*argv, str(out)]) == 0
    assert runs == [("seed300_new", "default"), ("seed301_new", "default")]
    rows = json.loads((out / "compare.json").read_text())
    assert [r["base"]["score"] for r in rows] == [-1300.0, -1301.0]
    assert [r["new"]["score"] for r in rows] == [-900.0, -900.0]
    text = (out / "compare.md").read_text()
    assert f"--base-from {earlier}" in text and "+400.5 ± 0.5" in text


def test_base_from_without_the_seed_stops_before_any_run(tmp_path, earlier, monkeypatch):
    monkeypatch.setattr(compare_policies, "run_case", lambda *args: pytest.fail("ran"))
    argv = ["--base-from", str(earlier), "--new", "default", "--seeds", "300-302"]
    with pytest.raises(SystemExit, match=r"no base episode for \[302\]"):
        compare_policies.main([*argv, "--out", str(tmp_path / "out")])
