"""The shipped identification (robot/identified_map.json): footstep map and stride model.

Written by ``stepsafe robot identify`` (robot.identify); loaded by :class:`robot.biped.Biped`
so the planner never re-runs the identification.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from functools import cache
from importlib.resources import files
from pathlib import Path

from controllers.errors import StepsafeError
from controllers.navigation.footstep_map import FootstepMap
from robot.gait_config import GaitConfig
from robot.stride import StrideModel

FILE_NAME = "identified_map.json"


@dataclass(frozen=True)
class Identified:
    """An identification record: the planner's map, the stride model and how they were made."""

    footstep_map: FootstepMap
    stride: StrideModel
    record: dict


def shipped_path() -> Path:
    return Path(str(files("robot") / FILE_NAME))


def load_identified(path: Path | None = None) -> Identified | None:
    """The identification at ``path`` (default: the shipped file), or ``None`` if absent."""
    path = path or shipped_path()
    if not path.exists():
        return None
    try:
        raw = json.loads(path.read_text())
        stride = dict(raw["stride"])
        if "capture_offset" in stride:
            stride["capture_offset"] = tuple(stride["capture_offset"])
        return Identified(FootstepMap(**raw["footstep_map"]), StrideModel(**stride), raw["record"])
    except (KeyError, TypeError, ValueError) as exc:
        raise StepsafeError(f"{path}: not an identification file ({exc})") from exc


def kinematic_map(gait: GaitConfig | None = None) -> FootstepMap:
    """The nominal gait's footstep map (before identification): its step length, width and
    time, unit heading gain, no bias and no error bound."""
    cfg = gait or GaitConfig()
    return FootstepMap(
        step_length=cfg.step_length,
        step_width=cfg.step_width,
        step_time=cfg.step_time,
        nominal_length=cfg.step_length,
    )


@cache
def walker_map() -> FootstepMap:
    """The biped's footstep map: the shipped identification's, or the kinematic map without
    one. The step model walks it and the scene format's ``[footstep_map]`` defaults to it, so a
    scene behaves the same on both models within its ``error_bound``. Read once (the map is
    frozen); ``stepsafe robot identify`` writes a new one for the next process."""
    identified = load_identified()
    return identified.footstep_map if identified else kinematic_map()


def save_identified(identified: Identified, path: Path | None = None) -> Path:
    path = path or shipped_path()
    data = {
        "footstep_map": asdict(identified.footstep_map),
        "stride": asdict(identified.stride),
        "record": identified.record,
    }
    # Written beside it, then moved over it in one step: every command reads this file (the
    # scene format's defaults), so an interrupted identification must not leave half of it.
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)
    return path
