"""Randomization ranges around what ``identify`` measured: the ``dr.json`` that
``train --dr-ranges`` and ``evaluate --dynamics`` read.

Each identified figure sets its range; a figure the logs could not give keeps the
range of ``TRAINING_RANDOMIZATION`` (the shipped planners'), and the notes say which:

- cube mass: the estimate ±``MASS_MARGIN`` (the estimator read 2.5–3.2 % high on the
  stand-in robot), as a scale of the nominal 94 g;
- camera delay: the median delay ±``DELAY_MARGIN_STEPS``;
- command latency: its interval widened by one tick on each side;
- tracking noise: the largest per-axis σ (one σ serves all axes in the simulators);
- cube and fingertip friction: the training ranges, their low ends raised (the cube's
  first) where the logs' friction bound (``identify_friction``) says the tip–cube μ =
  cube friction × tip friction (the simulators' product) is higher than their lowest;
- joint damping: not identified, the training range.
"""

from __future__ import annotations

import dataclasses

from trifinger_hrl import robot
from trifinger_hrl.diagnostics.identify import Estimate, TrackerIdentity
from trifinger_hrl.diagnostics.identify_friction import FrictionBound
from trifinger_hrl.diagnostics.identify_motors import MotorIdentity
from trifinger_hrl.platform.randomized import (
    NOMINAL_CUBE_FRICTION,
    NOMINAL_TIP_FRICTION,
    TRAINING_RANDOMIZATION,
    DynamicsRanges,
)

MASS_MARGIN = 0.15  # ± relative
DELAY_MARGIN_STEPS = 10  # ± [ticks]
MAX_NOISE_STD_M = 0.05  # the simulators' noise model takes σ below this


def identified_ranges(
    tracker: TrackerIdentity,
    motors: MotorIdentity,
    cube_mass_kg: Estimate,
    friction: FrictionBound,
) -> tuple[DynamicsRanges, list[str]]:
    """The ranges, and one note per field that kept the training range."""
    base, notes = TRAINING_RANDOMIZATION, []
    values = {}
    if cube_mass_kg.value is not None:
        scale = cube_mass_kg.value / robot.CUBE_MASS_KG
        values["cube_mass_scale"] = (scale * (1 - MASS_MARGIN), scale * (1 + MASS_MARGIN))
    else:
        notes.append(f"cube_mass_scale: the training range ({cube_mass_kg.not_identifiable})")
    delay = tracker.delay_s
    if delay.value is not None:
        steps = round(delay.value / robot.CONTROL_DT_S)
        values["camera_delay_steps"] = (
            max(steps - DELAY_MARGIN_STEPS, 0),
            steps + DELAY_MARGIN_STEPS,
        )
    else:
        notes.append(f"camera_delay_steps: the training range ({delay.not_identifiable})")
    latency = motors.latency_s
    if latency.value is not None:
        values["latency_steps"] = (
            max(round(latency.low / robot.CONTROL_DT_S) - 1, 0),
            round(latency.high / robot.CONTROL_DT_S) + 1,
        )
    else:
        notes.append(f"latency_steps: the training range ({latency.not_identifiable})")
    sigmas = [e.value for e in tracker.noise_std_m if e.value is not None]
    if len(sigmas) == 3 and max(sigmas) < MAX_NOISE_STD_M:
        values["position_noise_std_m"] = max(sigmas)
    else:
        reason = "not identifiable" if len(sigmas) < 3 else f"over {MAX_NOISE_STD_M} m"
        notes.append(f"position_noise_std_m: the training σ (the noise was {reason})")
    values |= _friction_ranges(base, friction, notes)
    notes.append("joint_damping_Nms_per_rad: the training range (not identified)")
    return dataclasses.replace(base, **values), notes


def _friction_ranges(base: DynamicsRanges, friction: FrictionBound, notes: list[str]) -> dict:
    """Cube and tip friction scales whose lowest product μ is at least the bound: the
    cube's low end raised first (up to its high end), then the tip's."""
    (cube_low, cube_high), (tip_low, tip_high) = base.cube_friction_scale, base.tip_friction_scale
    nominal_mu = NOMINAL_CUBE_FRICTION * NOMINAL_TIP_FRICTION
    lowest_mu = nominal_mu * cube_low * tip_low
    if friction.lower is None or friction.lower <= lowest_mu:
        reason = friction.not_identifiable or (
            f"the bound μ ≥ {friction.lower:.2f} is below the ranges' lowest μ {lowest_mu:.2f}"
        )
        notes.append(f"cube_friction_scale, tip_friction_scale: the training ranges ({reason})")
        return {}
    needed = friction.lower / nominal_mu  # cube scale × tip scale at the least
    cube_low = min(needed / tip_low, cube_high)
    tip_low = min(max(needed / cube_low, tip_low), tip_high)
    return {"cube_friction_scale": (cube_low, cube_high), "tip_friction_scale": (tip_low, tip_high)}
