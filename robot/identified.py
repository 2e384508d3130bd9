"""The shipped identification (robot/identified_map.json): footstep map and stride model.

Written by ``stepsafe robot identify`` (robot.identify); loaded by :class:`robot.biped.Biped`
so the planner never re-runs the identification.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from importlib.resources import files
from pathlib import Path

from controllers.errors import StepsafeError
from controllers.navigation.footstep_map import FootstepMap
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


def save_identified(identified: Identified, path: Path | None = None) -> Path:
    path = path or shipped_path()
    data = {
        "footstep_map": asdict(identified.footstep_map),
        "stride": asdict(identified.stride),
        "record": identified.record,
    }
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path
