"""GPU skinning of a clip that animates scale (the Godot robot's gun scales 30%
in 'shooting') equals the numpy reference, linear and dual quaternion."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.skinning import pose_skinning_matrices, skin_vertices
from morphplayer.render import skinning_data as sd

from tests.conftest import data_file

TOL = 1e-5


@pytest.mark.parametrize("skinning", ["linear", "dual_quaternion"])
def test_scaled_robot_matches_numpy(renderer, skinning):
    from morphplayer.io.gltf import read_gltf
    a = read_gltf(data_file("corpus/files/godot_platformer_robot.glb"))
    m, s = a.mesh, a.animations["shooting"]
    assert s.local_scale is not None
    h = renderer.add_character(m, skinning=skinning)
    moved = 0.0
    for f in range(s.num_frames):
        lp = None if s.local_pos is None else s.local_pos[f]
        skin = pose_skinning_matrices(m, s.local_rot[f], s.root_pos[f], lp, local_scale=s.local_scale[f])
        gpu = renderer.skin_on_gpu(h, skin)
        ref = (skin_vertices(m, skin) if skinning == "linear"
               else sd.skin_vertices_dq(m.positions, m.joints, m.weights, skin))
        assert np.abs(gpu - ref).max() <= TOL * m.size(), f
        rigid = skin_vertices(m, pose_skinning_matrices(m, s.local_rot[f], s.root_pos[f], lp))
        moved = max(moved, float(np.abs(ref - rigid).max()))
    # The scale shows: some vertices move by a visible fraction of the figure.
    assert moved > 0.005 * m.size()
