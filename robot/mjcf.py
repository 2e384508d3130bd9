"""The shipped MJCF, ``robot/biped.xml``, and the facts other packages read from it without
MuJoCo (the step model and the scene checks never import it)."""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from importlib.resources import files

from controllers.errors import check
from controllers.navigation.foot import FootGeometry


def model_path() -> str:
    """Path of the shipped MJCF, robot/biped.xml."""
    return str(files("robot") / "biped.xml")


@functools.cache
def foot_geometry() -> FootGeometry:
    """The feet's sole, from the box geoms ``left_foot`` and ``right_foot`` of the MJCF (their
    ``size`` or their default class's: half extents [m])."""
    root = ET.parse(model_path()).getroot()
    defaults = {d.get("class"): d.find("geom") for d in root.iter("default")}
    sizes = []
    for side in ("left", "right"):
        geom = root.find(f".//geom[@name='{side}_foot']")
        check(geom is not None, "robot/biped.xml", f"{side}_foot", "a geom of that name")
        size = geom.get("size") or defaults[geom.get("class")].get("size")
        sizes.append(tuple(float(v) for v in size.split()))
    check(sizes[0] == sizes[1], "robot/biped.xml foot sizes", sizes, "equal left and right")
    half_length, half_width, _ = sizes[0]
    return FootGeometry(length=2.0 * half_length, width=2.0 * half_width)
