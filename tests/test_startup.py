"""``trifinger-hrl startup``: the first seconds of MuJoCo episodes, measured."""

import json

import numpy as np
import pytest

from trifinger_hrl.diagnostics.startup import measure_startup
from trifinger_hrl.skills.grasp_and_carry import SkillConfig


@pytest.mark.parametrize("legs, grasp_s", [((0.7, 0.4, 0.3), 0.3), ((0.25, 0.15, 0.1), 0.1)])
def test_the_start_follows_the_approach_legs_and_the_grasp_ramp(legs, grasp_s):
    settings = (
        f"approach_leg_s={','.join(map(str, legs))}",
        f"grasp_s={grasp_s}",
        "approach_tip_speed_mps=0",  # the legs exactly as given
    )
    startups = measure_startup([3, 4], settings=settings, n_steps=3500)
    for s in startups:
        assert s.grasp_s == pytest.approx(sum(legs), abs=2e-3)
        assert s.carry_s == pytest.approx(sum(legs) + grasp_s, abs=2e-3)
        assert legs[0] + legs[1] < s.touch_s < s.carry_s  # on the last leg, in to the face
        assert 0.0 < s.touch_speed_mps < 0.5 and 0.5 < s.peak_joint_speed_radps < 6.0
        assert s.reached_s > s.carry_s or np.isnan(s.reached_s)
        assert s.cost > 0.0


def test_the_command_writes_its_table_and_refuses_bad_input(tmp_path, capsys):
    from trifinger_hrl.cli import EXIT_BAD_INPUT, main

    out = tmp_path / "s"
    fixed_legs = ["--set", "approach_tip_speed_mps=0"]  # the legs exactly as configured
    assert main(["startup", "--n", "2", "--steps", "2500", *fixed_legs, "--out", str(out)]) == 0
    legs_s = sum(SkillConfig().approach_leg_s)
    assert f"| grasp starts [s] | {legs_s:.2f}" in (out / "startup.md").read_text()
    assert len(json.loads((out / "startup.json").read_text())) == 2
    capsys.readouterr()
    assert main(["startup", "--n", "0"]) == EXIT_BAD_INPUT
    assert main(["startup", "--set", "grasp_s=-1"]) == EXIT_BAD_INPUT
    assert "grasp_s" in capsys.readouterr().err
