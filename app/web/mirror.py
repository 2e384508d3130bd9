"""Mirror a MuJoCo model into a viser scene.

This module only builds scene nodes and pushes poses; it holds no simulation logic and never
touches ``MjData``. The simulation loop hands it *copies* of the body poses (``xpos``, ``xquat``)
and it assigns them to one frame node per body, inside the caller's ``server.atomic()`` block.

Geometry is built once with trimesh from the model's geoms (box, sphere, capsule, cylinder,
ellipsoid, mesh); planes are skipped because the app draws its own ground.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import trimesh

if TYPE_CHECKING:
    import mujoco
    import viser

_PLANE, _HFIELD, _SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX, _MESH = range(8)


def geom_trimesh(model: mujoco.MjModel, geom_id: int) -> trimesh.Trimesh | None:
    """A trimesh of geom ``geom_id`` in its own frame, coloured by ``geom_rgba``; ``None`` if
    the geom is not drawable (plane, height field, invisible)."""
    gtype = int(model.geom_type[geom_id])
    size = np.asarray(model.geom_size[geom_id], dtype=float)
    rgba = np.asarray(model.geom_rgba[geom_id], dtype=float)
    if rgba[3] <= 0.0:
        return None
    if gtype == _BOX:
        mesh = trimesh.creation.box(extents=2.0 * size)
    elif gtype == _SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    elif gtype == _ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        mesh.apply_scale(size)
    elif gtype == _CAPSULE:
        mesh = trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=[12, 12])
    elif gtype == _CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=16)
    elif gtype == _MESH:
        mesh_id = int(model.geom_dataid[geom_id])
        v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
        f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
        mesh = trimesh.Trimesh(
            vertices=np.array(model.mesh_vert[v0 : v0 + nv]),
            faces=np.array(model.mesh_face[f0 : f0 + nf]),
            process=False,
        )
    else:
        return None
    mesh.visual.face_colors = np.clip(np.round(rgba * 255.0), 0, 255).astype(np.uint8)
    return mesh


class ModelMirror:
    """Scene nodes for every drawable geom of ``model``, grouped under one frame per body.

    Args:
        scene: the viser scene to draw into (``server.scene``).
        model: the MuJoCo model; read once at construction.
        root: scene-tree prefix for all nodes.
    """

    def __init__(self, scene: viser.SceneApi, model: mujoco.MjModel, *, root: str = "/robot"):
        self.root = root
        self._frames: dict[int, viser.FrameHandle] = {}
        self.geom_count = 0
        for geom_id in range(model.ngeom):
            body = int(model.geom_bodyid[geom_id])
            if body == 0:
                continue  # world geoms (the floor) are drawn by the app
            mesh = geom_trimesh(model, geom_id)
            if mesh is None:
                continue
            if body not in self._frames:
                self._frames[body] = scene.add_frame(f"{root}/body{body}", show_axes=False)
            scene.add_mesh_trimesh(
                f"{root}/body{body}/geom{geom_id}",
                mesh,
                position=tuple(float(v) for v in model.geom_pos[geom_id]),
                wxyz=tuple(float(v) for v in model.geom_quat[geom_id]),
            )
            self.geom_count += 1
        self.body_ids = np.array(sorted(self._frames), dtype=int)  # (B,) bodies with geometry
        self._sent: tuple[np.ndarray, np.ndarray] | None = None  # (B, 3), (B, 4) last assigned

    def update(self, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Assign body poses: ``xpos`` (nbody, 3) [m] and ``xquat`` (nbody, 4) wxyz, as copied
        from ``MjData`` by the loop. Call inside ``server.atomic()``.

        Only the poses that changed since the last call are assigned: each assignment costs a
        message to every client, and a robot standing still (paused, or in the frame of an edit,
        which is published without a tick) has none to send."""
        ids = self.body_ids
        pos, quat = xpos[ids], xquat[ids]
        if self._sent is None:
            moved_pos = moved_quat = np.ones(len(ids), dtype=bool)
        else:
            moved_pos = np.any(pos != self._sent[0], axis=1)
            moved_quat = np.any(quat != self._sent[1], axis=1)
        self._sent = (pos, quat)
        for k in np.flatnonzero(moved_pos | moved_quat):
            frame = self._frames[int(ids[k])]
            if moved_pos[k]:
                frame.position = pos[k]
            if moved_quat[k]:
                frame.wxyz = quat[k]

    def set_visible(self, visible: bool) -> None:
        for frame in self._frames.values():
            frame.visible = visible
