"""VRM files are glTF: ``.vrma`` (VRM Animation, no skin) and ``.vrm`` (an avatar GLB).

The real ``.vrma`` is three-vrm's test file: 53 nodes, no skin, its humanoid
bones named by the ``VRMC_vrm_animation`` extension's ``humanBones`` map, plus
an expression node ("happy") and a lookAt target that are no joints.
"""
from __future__ import annotations

import json
import shutil
import struct

import numpy as np

from morphplayer.cli import main
from morphplayer.io.gltf import read_gltf
from morphplayer.io.load import GLTF_SUFFIXES, MOTION_SUFFIXES, is_gltf, load_motion, split_spec
from tests.conftest import data_file


def _glb_json(path):
    d = path.read_bytes()
    n = struct.unpack_from("<I", d, 12)[0]
    return json.loads(d[20:20 + n])


def test_vrma_skeleton_is_the_human_bones_map():
    p = data_file("corpus/files/threevrm_test_vrma.vrma")
    js = _glb_json(p)
    bones = js["extensions"]["VRMC_vrm_animation"]["humanoid"]["humanBones"]
    want_nodes = sorted(b["node"] for b in bones.values())
    a = read_gltf(p)
    assert sorted(a.joint_nodes.tolist()) == want_nodes
    # The file's nodes are named as the bones: every joint is one.
    assert set(a.skeleton.names) == set(bones)
    assert a.skeleton.names[0] == "hips" and a.skeleton.parents[0] == -1
    assert "happy" not in a.skeleton.names and "lookAt" not in a.skeleton.names
    # The one joint channel (rightUpperArm's rotation) is read; the others are on non-joints.
    m = a.animations["animation0"]
    k = a.skeleton.names.index("rightUpperArm")
    assert np.ptp(m.local_rot[:, k], axis=0).max() > 0.1
    others = np.delete(np.arange(a.skeleton.num_joints), k)
    np.testing.assert_allclose(m.local_rot[:, others], np.broadcast_to(a.skeleton.rest_rot[others],
                                                                      m.local_rot[:, others].shape))


def test_every_dispatch_accepts_vrm_suffixes(tmp_path):
    assert {".vrm", ".vrma"} <= set(GLTF_SUFFIXES) <= set(MOTION_SUFFIXES)
    assert is_gltf("X.VRMA") and is_gltf("a/b.vrm") and not is_gltf("a.bvh")
    p = data_file("corpus/files/threevrm_test_vrma.vrma")
    assert split_spec(f"{p}#animation0") == (p, "animation0")
    assert load_motion(f"{p}#animation0").num_frames == 91
    # A VRM avatar is a GLB with a skin: a copy of RiggedSimple named .vrm loads like it.
    vrm = tmp_path / "avatar.vrm"
    shutil.copy(data_file("gltf/RiggedSimple.glb"), vrm)
    a = read_gltf(vrm)
    assert a.mesh is not None and load_motion(vrm).skeleton.names == a.skeleton.names


def test_cli_info_and_map_suggest_on_vrma(tmp_path, capsys):
    p = data_file("corpus/files/threevrm_test_vrma.vrma")
    cmu = data_file("bvh/01_01.bvh")
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "joints     51" in out and "hips" in out
    m = tmp_path / "m.json"
    assert main(["map", "suggest", str(cmu), str(p), "-o", str(m)]) == 0
    pairs = dict(map(tuple, json.loads(m.read_text())["pairs"]))
    # The big chains pair with the same sides (the file's left is the figure's left).
    assert pairs.get("Hips") == "hips"
    assert pairs.get("LeftUpLeg") == "leftUpperLeg" and pairs.get("RightUpLeg") == "rightUpperLeg"
    assert pairs.get("LeftForeArm") == "leftLowerArm" and pairs.get("RightForeArm") == "rightLowerArm"
    out_bvh = tmp_path / "onto_vrma.bvh"
    assert main(["retarget", str(cmu), "--onto", str(p), "--map", str(m), "-o", str(out_bvh)]) == 0
    assert out_bvh.exists()
    # OUT.glb = the .vrma plus the retargeted clip (a GLB by content, whatever its suffix).
    out_glb = tmp_path / "onto_vrma.glb"
    assert main(["retarget", str(cmu), "--onto", str(p), "--map", str(m), "-o", str(out_glb)]) == 0
    back = read_gltf(out_glb)
    assert list(back.animations) == ["animation0", "01_01"] and back.skeleton.names == read_gltf(p).skeleton.names
