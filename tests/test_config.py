"""One configuration tree (``planner.config.PolicyConfig``) reached in full by ``--set``."""

import json

import pytest

from trifinger_hrl.evaluation.evaluate import evaluate
from trifinger_hrl.planner.config import PolicyConfig, SettingError
from trifinger_hrl.planner.policies import policy_config, simulation_safety
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.skills.grasp_and_carry import SkillConfig
from trifinger_hrl.task import sample_trajectory


def test_safety_settings_reach_the_simulated_safety_layer_and_only_it():
    config = PolicyConfig().with_settings(["safety.max_pose_age_s=0.3", "grasp_s=0.2"])
    assert config.safety.max_pose_age_s == 0.3
    assert config.safety.enforce_watchdog is False  # it starts from SIMULATION_SAFETY
    assert config.skills.grasp_s == 0.2
    assert simulation_safety(["grasp_s=0.2"]) == SIMULATION_SAFETY
    assert simulation_safety(["safety.enforce_watchdog=yes"]).enforce_watchdog is True
    with pytest.raises(SettingError, match="'nope' is not one of: enforce_watchdog"):
        PolicyConfig().with_settings(["safety.nope=1"])
    with pytest.raises(SettingError, match="'safety' is not one of"):
        PolicyConfig().with_settings(["safety=1"])  # a name, not a field of the tree


def test_a_tuple_setting_takes_comma_separated_values():
    skills = PolicyConfig().with_settings(["approach_leg_s=0.35, 0.2,0.15"]).skills
    assert skills.approach_leg_s == (0.35, 0.2, 0.15)
    with pytest.raises(SettingError, match="give 3 comma-separated values, got 2"):
        PolicyConfig().with_settings(["approach_leg_s=0.3,0.2"])
    with pytest.raises(SettingError, match="'soon' is not a float"):
        PolicyConfig().with_settings(["approach_leg_s=0.3,soon,0.1"])
    with pytest.raises(SettingError, match="approach_leg_s"):  # SkillConfig's own check
        PolicyConfig().with_settings(["approach_leg_s=0.3,-1,0.1"])


def test_the_resolved_configuration_keeps_a_policys_own_defaults():
    assert policy_config("heuristic-force").skills.carry_mode == "force"
    assert policy_config("heuristic", ["grasp_s=0.2"]).skills.grasp_s == 0.2
    assert policy_config("hold").skills == SkillConfig()
    resolved = policy_config("default", ["safety.jump_slack_m=0.02"]).as_dict()
    assert resolved["safety"]["jump_slack_m"] == 0.02
    assert resolved["skills"]["timing"]["peak_speed_mps"] == SkillConfig().timing.peak_speed_mps


def test_an_evaluation_report_records_the_configuration_and_the_commit(tmp_path):
    settings = ("grasp_s=0.25", "safety.max_pose_age_s=0.4")
    evaluate(
        "heuristic",
        [(3, sample_trajectory(3))],
        tmp_path,
        workers=1,
        n_steps=200,
        progress=False,
        settings=settings,
        backend="mujoco",
    )
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["config"]["skills"]["grasp_s"] == 0.25
    assert report["config"]["safety"]["max_pose_age_s"] == 0.4
    assert report["code_commit"] is None or len(report["code_commit"].split("+")[0]) == 40
