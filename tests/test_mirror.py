"""The MuJoCo-to-viser mirror builds one node per drawable geom and follows body poses."""

import mujoco
import numpy as np
import pytest
import viser

from app.web.mirror import ModelMirror, geom_trimesh

XML = """
<mujoco>
  <worldbody>
    <geom type="plane" size="5 5 0.1"/>
    <body name="a" pos="0 0 1">
      <freejoint/>
      <geom type="box" size="0.1 0.2 0.3" rgba="1 0 0 1"/>
      <geom type="capsule" size="0.05 0.2" pos="0 0 0.4" rgba="0 1 0 1"/>
      <body name="b" pos="0.3 0 0">
        <joint type="hinge" axis="0 1 0"/>
        <geom type="sphere" size="0.07"/>
        <geom type="cylinder" size="0.05 0.1" rgba="0 0 1 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def server():
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def test_geom_meshes_have_model_extents():
    model = mujoco.MjModel.from_xml_string(XML)
    box = geom_trimesh(model, 1)
    np.testing.assert_allclose(box.extents, [0.2, 0.4, 0.6])
    capsule = geom_trimesh(model, 2)
    np.testing.assert_allclose(capsule.extents, [0.1, 0.1, 0.5], atol=1e-6)
    assert geom_trimesh(model, 0) is None  # plane
    assert geom_trimesh(model, 4) is None  # transparent


def test_mirror_builds_nodes_and_follows_poses(server):
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mirror = ModelMirror(server.scene, model)
    assert mirror.geom_count == 3
    assert list(mirror.body_ids) == [1, 2]
    data.qpos[:3] = [1.0, 2.0, 3.0]
    mujoco.mj_forward(model, data)
    with server.atomic():
        mirror.update(data.xpos.copy(), data.xquat.copy())
    np.testing.assert_allclose(mirror._frames[1].position, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(mirror._frames[2].position, [1.3, 2.0, 3.0])
