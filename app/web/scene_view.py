"""Draw a live session's frame into a viser scene: ground, path, obstacles, footsteps, robot.

:class:`SceneView` creates its nodes once and, per :class:`~app.web.frame.Frame`, assigns only
what changed since the frame it drew last: poses, visibility, instance arrays or shapes. It
knows nothing of the loop; the caller wraps :meth:`SceneView.draw` in one ``server.atomic()``
block. The robot itself is :class:`app.web.mirror.ModelMirror`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import trimesh
import viser

from app.web.frame import Frame
from app.web.mirror import ModelMirror
from controllers.navigation.footstep_map import Footstep
from controllers.navigation.obstacles import Ellipse, Obstacle
from robot.mjcf import foot_geometry

OBSTACLE_HEIGHT = 0.6  # [m] drawn height of the obstacle cylinders
_FOOT_H = 0.01  # [m] drawn thickness of footstep markers
_BORDER = 0.012  # [m] dark rim around each footprint, so overlapping prints stay apart
_LIFT = 0.003  # [m] every other print of a side is raised by this (no z-fighting)
LEFT_RGB, RIGHT_RGB = (60, 110, 220), (220, 80, 60)
PREVIEW_RGB = (170, 40, 230)  # violet: apart from the green path and the left/right soles
BACKUP_RGB = (0, 190, 200)  # cyan: the backup sequence, apart from the plan's violet


def yaw_quat(yaw: float | np.ndarray) -> np.ndarray:
    """(..., 4) wxyz of rotations by ``yaw`` [rad] about z."""
    yaw = np.nan_to_num(np.asarray(yaw, dtype=float))
    return np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=-1)


def quat_yaw(wxyz: np.ndarray) -> float:
    """The yaw [rad] of a wxyz quaternion (its rotation projected onto the ground)."""
    w, x, y, z = (float(v) for v in wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _foot_mesh(rgb: tuple[int, int, int], alpha: int = 255) -> trimesh.Trimesh:
    """A footprint the size of the sole (:func:`robot.mjcf.foot_geometry`, x along the
    heading): a dark rim and a coloured inset on top of it. Successive prints of one side
    overlap (a step is shorter than the sole); the rim keeps each one visible."""
    foot = foot_geometry()
    length, width = foot.length, foot.width
    rim = trimesh.creation.box(extents=(length, width, _FOOT_H))
    rim.visual.face_colors = (*(c // 3 for c in rgb), alpha)
    inset = trimesh.creation.box(extents=(length - 2 * _BORDER, width - 2 * _BORDER, _FOOT_H))
    inset.apply_translation((0.0, 0.0, 0.2 * _FOOT_H))
    inset.visual.face_colors = (*rgb, alpha)
    return trimesh.util.concatenate([rim, inset])


def _ellipse_mesh(a: float, b: float, rgb: tuple[int, int, int]) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius=1.0, height=OBSTACLE_HEIGHT, sections=48)
    mesh.apply_scale((a, b, 1.0))
    mesh.apply_translation((0.0, 0.0, OBSTACLE_HEIGHT / 2))
    mesh.visual.face_colors = (*rgb, 200)
    return mesh


def _loop_segments(points: np.ndarray, z: float) -> np.ndarray:
    """(N, 2, 3) segments of the closed polygon through (N, 2) points."""
    p3 = np.column_stack((points, np.full(len(points), z)))
    return np.stack((p3, np.roll(p3, -1, axis=0)), axis=1)


class _Batch:
    """Instances of one mesh whose count changes (e.g. footsteps taken), raised by ``lift``
    [m] (a batch drawn over another one)."""

    def __init__(
        self, scene: viser.SceneApi, name: str, mesh: trimesh.Trimesh, lift: float = 0.0
    ) -> None:
        self._scene, self._name, self._mesh, self._base = scene, name, mesh, lift
        self.count = -1
        self._handle: viser.BatchedGlbHandle | None = None

    def set(self, poses: np.ndarray) -> None:
        """(N, 3) x, y [m], yaw [rad]; re-sent only when they changed."""
        if len(poses) == self.count and self.count >= 0 and np.array_equal(poses, self._last):
            return
        self.count, self._last = len(poses), poses.copy()
        if not len(poses):
            if self._handle is not None:
                self._handle.visible = False
            return
        lift = self._base + _FOOT_H / 2 + _LIFT * (np.arange(len(poses)) % 2)
        pos = np.column_stack((poses[:, :2], lift))
        wxyz = yaw_quat(poses[:, 2])
        if self._handle is None:
            self._handle = self._scene.add_batched_meshes_trimesh(
                self._name, self._mesh, batched_wxyzs=wxyz, batched_positions=pos
            )
        else:
            self._handle.batched_positions = pos.astype(np.float32)
            self._handle.batched_wxyzs = wxyz.astype(np.float32)
            self._handle.visible = True


class SceneView:
    """The session's scene nodes.

    Args:
        server: the viser server.
        model: the biped's MuJoCo model (mirrored once).
        on_gizmo: called as ``on_gizmo(index, event)`` when obstacle ``index``'s gizmo moves.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        model,
        *,
        on_gizmo: Callable[[int, viser.TransformControlsEvent], None],
    ) -> None:
        self.server = server
        scene = server.scene
        self._on_gizmo = on_gizmo
        scene.set_up_direction("+z")
        scene.add_grid("/ground", width=20.0, height=20.0, cell_size=0.5, position=(5.0, 0.0, 0.0))
        self.mirror = ModelMirror(scene, model, root="/robot")
        self._taken = {
            True: _Batch(scene, "/footsteps/left", _foot_mesh(LEFT_RGB)),
            False: _Batch(scene, "/footsteps/right", _foot_mesh(RIGHT_RGB)),
        }
        # The footsteps ahead (the committed horizon, or the one-step planner rolled out) and
        # the committed backup: one batched mesh each, sized by the frame (at most
        # edits.MAX_PREVIEW footsteps each).
        self._preview = _Batch(scene, "/preview", _foot_mesh(PREVIEW_RGB, 190))
        self._backup = _Batch(scene, "/backup", _foot_mesh(BACKUP_RGB, 150), 2 * _LIFT)
        self._chosen = scene.add_mesh_trimesh(
            "/chosen", _foot_mesh((255, 170, 0)), visible=False, scale=(1.0, 1.0, 2.0)
        )
        self._path_key: bytes | None = None
        self._drawn_chosen: Footstep | None = None
        self._gizmos: list[viser.TransformControlsHandle] = []
        self._shapes: list[tuple | None] = []
        self._written: list[tuple[float, float, float] | None] = []  # pose last sent per gizmo
        self.dragging: set[int] = set()
        self.gizmo_scale = 0.6

    # --- obstacles ------------------------------------------------------------------------------
    def _ensure_obstacles(self, n: int) -> None:
        scene = self.server.scene
        while len(self._gizmos) > n:
            self._gizmos.pop().remove()
            self._shapes.pop()
            self._written.pop()
        while len(self._gizmos) < n:
            i = len(self._gizmos)
            g = scene.add_transform_controls(
                f"/obstacles/{i}",
                scale=self.gizmo_scale,
                active_axes=(True, True, False),
                depth_test=False,
            )
            g.on_update(lambda event, i=i: self._on_gizmo(i, event))
            self._gizmos.append(g)
            self._shapes.append(None)
            self._written.append(None)

    def invalidate(self, i: int) -> None:
        """Send gizmo ``i``'s pose from the session again on the next frame."""
        if i < len(self._written):
            self._written[i] = None

    def _draw_obstacle(self, i: int, o: Obstacle, centre: np.ndarray, inflation: float) -> None:
        e = o.ellipse
        shape = (e.semi_axes, inflation, o.moving)
        g = self._gizmos[i]
        if self._shapes[i] != shape:
            self._shapes[i] = shape
            rgb = (200, 60, 160) if o.moving else (150, 150, 150)
            self.server.scene.add_mesh_trimesh(
                f"/obstacles/{i}/body", _ellipse_mesh(*e.semi_axes, rgb)
            )
            # In the gizmo's frame, which carries the centre and the yaw.
            ring = Ellipse((0.0, 0.0), e.semi_axes).inflated(inflation).sample(64)
            self.server.scene.add_line_segments(
                f"/obstacles/{i}/inflated",
                _loop_segments(ring, 0.01),
                colors=(255, 120, 0),
                thickness=0.02,
            )
        if i in self.dragging:
            return  # the user owns this gizmo while dragging it
        # Write the pose only when the session's pose changed since we last wrote it. Comparing
        # with the gizmo's own pose instead would undo a user's move whose callback has not run
        # yet (viser updates the handle, then calls back on its thread pool).
        pose = (float(centre[0]), float(centre[1]), float(e.yaw))
        if self._written[i] != pose:
            self._written[i] = pose
            g.position = np.array([pose[0], pose[1], 0.0])
            g.wxyz = yaw_quat(pose[2])

    # --- frame ----------------------------------------------------------------------------------
    def draw(self, frame: Frame) -> None:
        """Assign the frame's poses and shapes; call inside ``server.atomic()``."""
        self.mirror.update(frame.xpos, frame.xquat)
        self._ensure_obstacles(len(frame.obstacles))
        for i, (o, c) in enumerate(zip(frame.obstacles, frame.centres, strict=True)):
            self._draw_obstacle(i, o, c, frame.inflation)
        self._draw_path(frame)
        for left, batch in self._taken.items():
            batch.set(frame.footsteps[frame.sides == left])
        self._preview.set(frame.preview)
        self._backup.set(frame.backup)
        if frame.chosen != self._drawn_chosen:  # a new one at each touchdown
            self._drawn_chosen = c = frame.chosen
            if c is None:
                self._chosen.visible = False
            else:
                self._chosen.position = (c.x, c.y, _FOOT_H)
                self._chosen.wxyz = yaw_quat(c.heading)
                self._chosen.visible = True

    def _draw_path(self, frame: Frame) -> None:
        key = frame.path.tobytes() + frame.path_points.tobytes()
        if key == self._path_key:
            return
        self._path_key = key
        p = np.column_stack((frame.path, np.full(len(frame.path), 0.015)))
        self.server.scene.add_line_segments(
            "/path/line", np.stack((p[:-1], p[1:]), axis=1), colors=(20, 160, 60), thickness=0.03
        )
        pts = frame.path_points
        self.server.scene.add_point_cloud(
            "/path/points",
            np.column_stack((pts, np.full(len(pts), 0.01))).reshape(-1, 3),
            colors=(20, 120, 40),
            point_size=0.06,
            visible=bool(len(pts)),
        )
