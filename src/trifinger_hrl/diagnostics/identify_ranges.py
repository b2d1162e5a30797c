"""Randomization ranges around what ``identify`` measured: the ``dr.json`` that
``train --dr-ranges`` and ``evaluate --dynamics`` read.

Each identified figure sets its range; a figure the logs could not give keeps the
range of ``TRAINING_RANDOMIZATION`` (the shipped planners'), and the notes say which:

- cube mass: the estimate ±``MASS_MARGIN`` (the estimator read 2.5–3.2 % high on the
  stand-in robot), as a scale of the nominal 94 g;
- camera delay: the median delay ±``DELAY_MARGIN_STEPS``;
- command latency: its interval widened by one tick on each side;
- tracking noise: the largest per-axis σ (one σ serves all axes in the simulators);
- cube and fingertip friction, joint damping: not identified, the training ranges.
"""

from __future__ import annotations

import dataclasses

from trifinger_hrl import robot
from trifinger_hrl.diagnostics.identify import Estimate, TrackerIdentity
from trifinger_hrl.diagnostics.identify_motors import MotorIdentity
from trifinger_hrl.platform.randomized import TRAINING_RANDOMIZATION, DynamicsRanges

MASS_MARGIN = 0.15  # ± relative
DELAY_MARGIN_STEPS = 10  # ± [ticks]
MAX_NOISE_STD_M = 0.05  # the simulators' noise model takes σ below this


def identified_ranges(
    tracker: TrackerIdentity, motors: MotorIdentity, cube_mass_kg: Estimate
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
    notes.append(
        "cube_friction_scale, tip_friction_scale, joint_damping_Nms_per_rad: "
        "the training ranges (not identified)"
    )
    return dataclasses.replace(base, **values), notes
