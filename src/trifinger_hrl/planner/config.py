"""A policy's configuration: one tree, every leaf reachable by ``--set NAME=VALUE``.

::

    PolicyConfig
    ├── skills: SkillConfig   the skills and the re-grasp options, by their own names:
    │                         grasp_s, approach_leg_s (comma-separated), timing.peak_speed_mps,
    │                         qp.friction_coefficient, regrasp_table, …
    └── safety: SafetyConfig  the safety layer in simulation: safety.max_pose_age_s, …
                              (the real robot's run always uses ``SafetyConfig()``)

``PolicyConfig().with_settings(settings)`` is the one parser of settings; ``load_policy``
builds the skills from it and the simulated runs their safety layer. ``as_dict`` is
the resolved tree that reports and model cards record.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.platform.safety import SIMULATION_SAFETY, SafetyConfig
from trifinger_hrl.skills.grasp_and_carry import SkillConfig


class SettingError(TrifingerHrlError, ValueError):
    """A ``name=value`` setting that does not fit ``PolicyConfig``."""


@dataclass(frozen=True)
class PolicyConfig:
    skills: SkillConfig = field(default_factory=SkillConfig)
    safety: SafetyConfig = SIMULATION_SAFETY

    def with_settings(self, settings: Sequence[str]) -> PolicyConfig:
        """A copy with ``"name=value"`` settings applied: ``safety.<field>`` sets the
        safety layer, any other name the skills (``timing.anticipation_s=0.3``).

        Raises:
            SettingError: for an unknown name or a value of the wrong type.
        """
        skills, safety = self.skills, self.safety
        for setting in settings:
            name, sep, value = setting.partition("=")
            if not sep:
                raise SettingError(f"setting {setting!r} is not of the form name=value")
            path = name.strip().split(".")
            if path[0] == "safety" and len(path) > 1:
                safety = _replace_path(safety, path[1:], value.strip(), setting)
            else:
                skills = _replace_path(skills, path, value.strip(), setting)
        return PolicyConfig(skills, safety)

    def as_dict(self) -> dict:
        """The resolved tree as plain JSON values."""
        return dataclasses.asdict(self)


def _replace_path(config, path: list[str], value: str, setting: str):
    fields = {f.name: f for f in dataclasses.fields(config)}
    if path[0] not in fields:
        known = ", ".join(sorted(fields))
        raise SettingError(f"unknown setting {setting!r}; {path[0]!r} is not one of: {known}")
    current = getattr(config, path[0])
    if len(path) > 1:
        if not dataclasses.is_dataclass(current):
            raise SettingError(f"unknown setting {setting!r}: {path[0]!r} has no fields")
        new = _replace_path(current, path[1:], value, setting)
    elif dataclasses.is_dataclass(current):
        raise SettingError(
            f"setting {setting!r}: {path[0]!r} cannot be set from the command line "
            "(set its fields: name.field=value)"
        )
    else:
        new = _parse(current, value, setting)
    try:
        return dataclasses.replace(config, **{path[0]: new})
    except ValueError as err:
        raise SettingError(f"setting {setting!r}: {err}") from None


def _parse(current, value: str, setting: str):
    """``value`` as the type of ``current``; a tuple as comma-separated items."""
    if isinstance(current, tuple):
        items = [item.strip() for item in value.split(",")]
        if len(items) != len(current):
            raise SettingError(
                f"setting {setting!r}: give {len(current)} comma-separated values, got {len(items)}"
            )
        return tuple(_parse(old, item, setting) for old, item in zip(current, items, strict=True))
    try:
        return _parse_bool(value) if isinstance(current, bool) else type(current)(value)
    except ValueError:
        raise SettingError(
            f"setting {setting!r}: {value!r} is not a {type(current).__name__}"
        ) from None


def _parse_bool(value: str) -> bool:
    words = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}
    if value.lower() not in words:
        raise ValueError(value)
    return words[value.lower()]
