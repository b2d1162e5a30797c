"""Shared fixtures: short episodes and the official trajectory generator."""

import json

import pytest

from trifinger_hrl.task import sample_trajectory


@pytest.fixture(scope="session")
def trajectory():
    return sample_trajectory(0)


@pytest.fixture()
def goal_json_file(tmp_path, trajectory):
    path = tmp_path / "goal.json"
    path.write_text(json.dumps({"goal": trajectory.to_official()}))
    return path
