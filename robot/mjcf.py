"""The shipped MJCF, ``robot/biped.xml``, and the facts other packages read from it without
MuJoCo (the step model and the scene checks never import it)."""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from importlib.resources import files

from controllers.errors import check
from controllers.navigation.body_cover import BodyGeometry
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


@functools.cache
def body_geometry() -> BodyGeometry:
    """The trunk and legs the planner keeps clear, from the MJCF: the largest half extents
    along x and y of the box geoms ``pelvis`` and ``torso`` and the largest
    radius of the capsules of the thigh and shank bodies [m]."""
    root = ET.parse(model_path()).getroot()
    halves, widths = [], []
    for name in ("pelvis", "torso"):
        geom = root.find(f".//geom[@name='{name}']")
        check(geom is not None, "robot/biped.xml", name, "a geom of that name")
        check(
            geom.get("type") == "box", f"robot/biped.xml geom {name} type", geom.get("type"), "box"
        )
        size = [float(v) for v in geom.get("size").split()]
        halves.append(size[0])
        widths.append(size[1])
    radii = []
    for side in ("left", "right"):
        for link in ("thigh", "shank"):
            body = root.find(f".//body[@name='{side}_{link}']")
            check(body is not None, "robot/biped.xml", f"{side}_{link}", "a body of that name")
            geom = body.find("geom")
            check(
                geom is not None and geom.get("type") == "capsule",
                f"robot/biped.xml body {side}_{link}",
                None if geom is None else geom.get("type"),
                "a capsule geom",
            )
            radii.append(float(geom.get("size").split()[0]))
    return BodyGeometry(
        trunk_half_length=max(halves), trunk_half_width=max(widths), leg_radius=max(radii)
    )
