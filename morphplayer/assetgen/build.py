"""Regenerate the built-in assets: ``python -m morphplayer.assetgen.build [--out DIR]``.

Writes (paths relative to the output folder, default the repository's
``assets/``): ``human.bvh``, ``human.glb`` (mesh + "Walk"), ``dog.bvh``,
``dog.glb`` (mesh + "Walk"), ``dog_to_human.map.json`` and
``demo.scene.json``.  Deterministic: no randomness, no timestamps, rounded
intermediate values, so rebuilding gives the same bytes and the committed
files do not churn.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import atomic_write
from ..io.bvh import write_bvh
from ..io.gltf_write import write_glb
from ..resources import assets_dir
from .bodies import DOG_COLOR, HUMAN_COLOR, dog_body, human_body
from .gait import dog_walk, human_walk
from .meshgen import build_skinned_mesh
from .skeletons import DOG_TO_HUMAN_PAIRS, dog_skeleton, human_skeleton

__all__ = ["Character", "make_human", "make_dog", "build_all", "main", "SCENE"]

# Grid spacing (m) and triangle budget per character.
HUMAN_MESH = dict(spacing=0.006, target_faces=7000)
DOG_MESH = dict(spacing=0.006, target_faces=6000)

SCENE = {"version": 1,
         "a": {"motion": "dog.glb#Walk", "mesh": "dog.glb"},
         "b": {"motion": "human.glb#Walk", "mesh": "human.glb"},
         "map": "dog_to_human.map.json",
         "transition": {"at": "auto", "length": 1.5, "curve": "smoothstep"},
         "camera": {"follow": True}}


@dataclass
class Character:
    name: str
    skeleton: object
    walk: object      # gait.WalkPlan
    mesh: object      # core.skinning.SkinnedMesh


def make_human() -> Character:
    sk = human_skeleton()
    return Character("human", sk, human_walk(sk),
                     build_skinned_mesh(sk, human_body(sk), color=HUMAN_COLOR, name="Human", **HUMAN_MESH))


def make_dog() -> Character:
    sk = dog_skeleton()
    return Character("dog", sk, dog_walk(sk),
                     build_skinned_mesh(sk, dog_body(sk), color=DOG_COLOR, name="Dog", **DOG_MESH))


def _write_json(path: Path, text: str) -> None:
    with atomic_write(path, "w") as f:
        f.write(text)


def map_json() -> str:
    """The dog -> human mapping file (DESIGN.md format), one pair a line."""
    pairs = ",\n".join(f"    {json.dumps(p)}" for p in DOG_TO_HUMAN_PAIRS)
    return ('{\n  "source": "dog.bvh",\n  "target": "human.bvh",\n'
            f'  "pairs": [\n{pairs}\n  ]\n}}\n')


def build_all(out_dir=None, verbose: bool = False) -> dict:
    """Generate every asset into ``out_dir`` (default: the built-in assets
    folder, see :func:`morphplayer.resources.assets_dir`); returns ``{file name: Path}``."""
    out = Path(out_dir) if out_dir is not None else assets_dir()
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for make in (make_human, make_dog):
        t0 = time.perf_counter()
        ch = make()
        motion = ch.walk.motion
        if not ch.walk.reached:
            raise RuntimeError(f"{ch.name}: walk has IK targets out of reach")
        write_bvh(out / f"{ch.name}.bvh", motion)
        write_glb(out / f"{ch.name}.glb", ch.skeleton, {"Walk": motion}, ch.mesh, name=ch.mesh.name)
        written[f"{ch.name}.bvh"] = out / f"{ch.name}.bvh"
        written[f"{ch.name}.glb"] = out / f"{ch.name}.glb"
        if verbose:
            print(f"{ch.name}: {ch.skeleton.num_joints} joints, {motion.num_frames} frames, "
                  f"{ch.mesh.num_vertices} vertices, {len(ch.mesh.triangles)} triangles, "
                  f"{time.perf_counter() - t0:.1f} s")
    _write_json(out / "dog_to_human.map.json", map_json())
    _write_json(out / "demo.scene.json", json.dumps(SCENE, indent=2) + "\n")
    written["dog_to_human.map.json"] = out / "dog_to_human.map.json"
    written["demo.scene.json"] = out / "demo.scene.json"
    if verbose:
        total = sum(p.stat().st_size for p in written.values())
        for n, p in written.items():
            print(f"  {n}: {p.stat().st_size / 1024:.0f} KiB")
        print(f"  total {total / 1024:.0f} KiB in {out}")
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m morphplayer.assetgen.build", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(assets_dir()), help="output folder (default: the repository's assets/)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    build_all(args.out, verbose=True)
    print(f"built in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
