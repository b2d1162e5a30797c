import numpy as np
import pytest

from trifinger_hrl.evaluation.analysis import cost_breakdown
from trifinger_hrl.official import mct
from trifinger_hrl.runtime.results import EpisodeTrace
from trifinger_hrl.task import parse_trajectory


def test_breakdown_bins_add_up_to_the_official_cost():
    trajectory = parse_trajectory([[0, [0.0, 0.0, 0.05]], [4000, [0.05, 0.0, 0.08]]])
    n = 8000
    goals = np.where(np.arange(n)[:, None] < 4000, [0.0, 0.0, 0.05], [0.05, 0.0, 0.08])
    cube = goals + np.array([0.003, 0.0, -0.002])
    cube[:1000] = [0.0, 0.0, 0.0325]  # still on the table: startup
    official = trajectory.to_official()
    cost = np.array([mct.evaluate_state(official, t, p) for t, p in enumerate(cube)])
    result = cost_breakdown(EpisodeTrace(cube, goals, cost), trajectory)
    assert result.total == pytest.approx(cost.sum())
    assert result.startup == pytest.approx(cost[:1000].sum())
    assert result.transit_xy == pytest.approx(3000 * 0.003 / 0.39 / 2)
    assert result.steady_z == pytest.approx(4000 * 0.002 / 0.1 / 2)
