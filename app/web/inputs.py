"""What the browser may ask the web app for: scenes from an allow-list, points typed as text.

The scene picker offers the shipped scenes and the ``*.toml`` files directly inside one user
folder; a choice is a key of :func:`scene_catalogue`, so nothing else on disk is reachable.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.scenes.scene import Scene, load_scene, load_shipped, shipped_scenes
from app.web import edits
from app.web.bounds import MAX_POINTS, MAX_TEXT, short


def scene_catalogue(user_dir: Path | None) -> dict[str, Callable[[], Scene]]:
    """Picker label -> loader, for the shipped scenes and ``user_dir/*.toml``."""
    out: dict[str, Callable[[], Scene]] = {"playground (default)": default_scene}
    for name in shipped_scenes():
        out[name] = lambda name=name: load_shipped(name)
    if user_dir is not None and user_dir.is_dir():
        root = user_dir.resolve()
        for f in sorted(user_dir.glob("*.toml")):
            # A symlink may point anywhere: list only files that really are in the folder.
            if f.is_file() and f.resolve().parent == root:
                out[f"user: {f.name}"] = lambda f=f: load_scene(f)
    return out


def pick_scene(catalogue: dict[str, Callable[[], Scene]], label: object) -> Scene:
    """Load the scene the picker's ``label`` names; anything not listed is refused."""
    loader = catalogue.get(label) if isinstance(label, str) else None
    if loader is None:
        raise edits.EditError(f"scene = {short(label)}: expected one of the listed scenes")
    return loader()


def default_scene() -> Scene:
    """The app's default scene (app/scenes/default.toml)."""
    from importlib.resources import files

    from app.scenes.scene import loads_scene

    text = files("app.scenes").joinpath("default.toml").read_text("utf-8")
    return loads_scene(text, source="app/scenes/default.toml")


def parse_points(text: str) -> tuple[tuple[float, float], ...]:
    """``"x, y; x, y; ..."`` -> points [m]; refuses anything else with a message, and text
    longer than :data:`app.web.bounds.MAX_TEXT` or with more points than a scene holds."""
    if not isinstance(text, str) or len(text) > MAX_TEXT:
        size = len(text) if isinstance(text, str) else type(text).__name__
        raise edits.EditError(f"path points = <text of {size} characters>: at most {MAX_TEXT}")
    parts = [p for p in text.replace("\n", ";").split(";") if p.strip()]
    if len(parts) > MAX_POINTS:
        raise edits.EditError(f"path points: more than {MAX_POINTS} points")
    out = []
    for i, part in enumerate(parts):
        try:
            x, y = (float(v) for v in part.split(","))
        except ValueError:
            raise edits.EditError(
                f"path point {i + 1} = {part.strip()!r}: expected 'x, y'"
            ) from None
        out.append((x, y))
    return tuple(out)


def format_points(points: np.ndarray) -> str:
    """(N, 2) points [m] -> ``"x, y; x, y; ..."`` (cm resolution)."""
    return "; ".join(f"{x:.2f}, {y:.2f}" for x, y in np.asarray(points).reshape(-1, 2))


def path_spacing(samples: np.ndarray) -> float:
    """Mean distance [m] between consecutive (M, 2) path samples."""
    return float(np.linalg.norm(np.diff(samples, axis=0), axis=1).mean())


def parse_number(label: str, text: str, *, integer: bool = False) -> float:
    """A number typed into field ``label``: Python's float syntax (``0.9``, ``-2``, ``1e-3``),
    finite; with ``integer``, a whole number. The browser's number inputs are not used because
    they send every keystroke (``0`` of ``0.9``) and drop an exponent's ``e`` (``1e400`` ->
    ``1400``)."""
    s = str(text).strip()
    try:
        value = float(s)
    except ValueError:
        raise edits.EditError(f"{label} = {s!r}: not a number") from None
    if not math.isfinite(value):
        raise edits.EditError(f"{label} = {s!r}: must be a finite number")
    if integer and value != int(value):
        raise edits.EditError(f"{label} = {s!r}: must be a whole number")
    return int(value) if integer else value


def format_number(value: float) -> str:
    """A session value as a field shows it (6 significant digits)."""
    return f"{value:.6g}"
