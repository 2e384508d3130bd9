"""What the browser may ask the web app for: scenes from an allow-list, points typed as text.

The scene picker offers the shipped scenes and the ``*.toml`` files directly inside one user
folder; a choice is a key of :func:`scene_catalogue`, so nothing else on disk is reachable.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.scenes.scene import Scene, load_scene, load_shipped, shipped_scenes
from app.web import edits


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


def default_scene() -> Scene:
    """The app's default scene (app/scenes/default.toml)."""
    from importlib.resources import files

    from app.scenes.scene import loads_scene

    text = files("app.scenes").joinpath("default.toml").read_text("utf-8")
    return loads_scene(text, source="app/scenes/default.toml")


def parse_points(text: str) -> tuple[tuple[float, float], ...]:
    """``"x, y; x, y; ..."`` -> points [m]; refuses anything else with a message."""
    out = []
    for i, part in enumerate(p for p in text.replace("\n", ";").split(";") if p.strip()):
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
