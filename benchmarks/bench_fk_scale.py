"""FK with and without animated joint scale (``Motion.local_scale``).

    .venv/bin/python benchmarks/bench_fk_scale.py

- ``rigid``: ``motion_fk`` of CMU 01_01 (2752 frames x 31 joints), no scale:
  the path every BVH and most glTF clips take (must not regress);
- ``scaled``: the same frames with a scale on every joint (``fk_affine``,
  which also forms the 3x3 affine frames skinning needs);
- ``robot``: the Godot robot's ``shooting`` clip (14 frames x 27 joints,
  its gun scales 30%): FK + skinning matrices, what the player pays per clip.

Figures are medians in ms (min and p90 beside them) on this machine.
"""
from __future__ import annotations

import numpy as np

from common import DATA, machine, timeit

from morphplayer.core import motion_fk
from morphplayer.core.fk import fk_affine
from morphplayer.core.skinning import pose_skinning_matrices
from morphplayer.io.bvh import read_bvh
from morphplayer.io.gltf import read_gltf


def main() -> None:
    m = read_bvh(DATA / "bvh" / "01_01.bvh")
    m.local_rot  # resolve the deferred rotations outside the timings
    rng = np.random.default_rng(0)
    scale = rng.uniform(0.7, 1.3, size=(m.num_frames, m.skeleton.num_joints, 3))
    rows = {
        "rigid motion_fk 01_01": timeit(lambda: motion_fk(m), repeat=31),
        "scaled fk_affine 01_01": timeit(lambda: fk_affine(m.skeleton, m.local_rot, m.root_pos, None, scale), repeat=11),
    }
    robot = DATA / "corpus" / "files" / "godot_platformer_robot.glb"
    if robot.exists():
        a = read_gltf(robot)
        s = a.animations["shooting"]
        rows["robot shooting fk+skin (scaled)"] = timeit(
            lambda: pose_skinning_matrices(a.mesh, s.local_rot, s.root_pos, s.local_pos, local_scale=s.local_scale))
        rows["robot shooting fk+skin (scale dropped)"] = timeit(
            lambda: pose_skinning_matrices(a.mesh, s.local_rot, s.root_pos, s.local_pos))
    print(machine())
    for k, r in rows.items():
        print(f"{k:40s} {r['median_ms']:8.2f} ms  (min {r['min_ms']:.2f}, p90 {r['p90_ms']:.2f})")


if __name__ == "__main__":
    main()
