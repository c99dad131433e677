"""Regenerate the built-in assets: ``python -m morphplayer.assetgen.build [--out DIR]``.

Writes (paths relative to the output folder, default the repository's
``assets/``): ``human.bvh``, ``human.glb`` (mesh + "Walk"), ``dog.bvh``,
``dog.glb`` (mesh + "Walk"), ``shark.bvh``, ``shark.glb`` (mesh + "Swim"),
the maps ``dog_to_human.map.json``, ``shark_to_human.map.json``,
``human_to_shark.map.json``, ``demo.scene.json`` and the built-in scenes
``scenes/*.scene.json`` (:mod:`.scenes`).  Deterministic: no randomness, no timestamps, rounded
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
from .bodies import DOG_COLOR, HUMAN_COLOR, SHARK_COLOR, dog_body, human_body, shark_body
from .gait import dog_walk, human_walk
from .meshgen import build_skinned_mesh
from .scenes import SCENES, scene_json
from .shark import HUMAN_TO_SHARK_PAIRS, SHARK_TO_HUMAN_PAIRS, shark_skeleton, shark_swim
from .skeletons import DOG_TO_HUMAN_PAIRS, dog_skeleton, human_skeleton

__all__ = ["Character", "make_human", "make_dog", "make_shark", "build_all", "main", "SCENE", "MAPS"]

# Grid spacing (m) and triangle budget per character.
HUMAN_MESH = dict(spacing=0.006, target_faces=7000)
DOG_MESH = dict(spacing=0.006, target_faces=6000)
SHARK_MESH = dict(spacing=0.007, target_faces=6000)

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
    walk: object      # gait.WalkPlan, or None for a clip made otherwise (the shark's swim)
    mesh: object      # core.skinning.SkinnedMesh
    clip: object = None   # core.motion.Motion when ``walk`` is None

    @property
    def motion(self):
        return self.walk.motion if self.walk is not None else self.clip

    @property
    def reached(self) -> bool:
        return self.walk is None or self.walk.reached


def make_human() -> Character:
    sk = human_skeleton()
    return Character("human", sk, human_walk(sk),
                     build_skinned_mesh(sk, human_body(sk), color=HUMAN_COLOR, name="Human", **HUMAN_MESH))


def make_dog() -> Character:
    sk = dog_skeleton()
    return Character("dog", sk, dog_walk(sk),
                     build_skinned_mesh(sk, dog_body(sk), color=DOG_COLOR, name="Dog", **DOG_MESH))


def make_shark() -> Character:
    sk = shark_skeleton()
    return Character("shark", sk, None,
                     build_skinned_mesh(sk, shark_body(sk), color=SHARK_COLOR, name="Shark", floor=None,
                                        **SHARK_MESH), shark_swim(sk))


def _write_json(path: Path, text: str) -> None:
    with atomic_write(path, "w") as f:
        f.write(text)


# Map file name -> (source, target, pairs).
MAPS = {
    "dog_to_human.map.json": ("dog.bvh", "human.bvh", DOG_TO_HUMAN_PAIRS),
    "shark_to_human.map.json": ("shark.bvh", "human.bvh", SHARK_TO_HUMAN_PAIRS),
    "human_to_shark.map.json": ("human.bvh", "shark.bvh", HUMAN_TO_SHARK_PAIRS),
}


def map_json(name: str = "dog_to_human.map.json") -> str:
    """A built-in mapping file (DESIGN.md format, :data:`MAPS`), one pair a line."""
    source, target, pairs = MAPS[name]
    body = ",\n".join(f"    {json.dumps(p)}" for p in pairs)
    return (f'{{\n  "source": {json.dumps(source)},\n  "target": {json.dumps(target)},\n'
            f'  "pairs": [\n{body}\n  ]\n}}\n')


def build_all(out_dir=None, verbose: bool = False) -> dict:
    """Generate every asset into ``out_dir`` (default: the built-in assets
    folder, see :func:`morphplayer.resources.assets_dir`); returns ``{file name: Path}``."""
    out = Path(out_dir) if out_dir is not None else assets_dir()
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for make in (make_human, make_dog, make_shark):
        t0 = time.perf_counter()
        ch = make()
        motion = ch.motion
        if not ch.reached:
            raise RuntimeError(f"{ch.name}: walk has IK targets out of reach")
        write_bvh(out / f"{ch.name}.bvh", motion)
        write_glb(out / f"{ch.name}.glb", ch.skeleton, {motion.name: motion}, ch.mesh, name=ch.mesh.name)
        written[f"{ch.name}.bvh"] = out / f"{ch.name}.bvh"
        written[f"{ch.name}.glb"] = out / f"{ch.name}.glb"
        if verbose:
            print(f"{ch.name}: {ch.skeleton.num_joints} joints, {motion.num_frames} frames, "
                  f"{ch.mesh.num_vertices} vertices, {len(ch.mesh.triangles)} triangles, "
                  f"{time.perf_counter() - t0:.1f} s")
    for name in MAPS:
        _write_json(out / name, map_json(name))
        written[name] = out / name
    _write_json(out / "demo.scene.json", json.dumps(SCENE, indent=2) + "\n")
    written["demo.scene.json"] = out / "demo.scene.json"
    (out / "scenes").mkdir(exist_ok=True)
    for name in SCENES:
        rel = f"scenes/{name}.scene.json"
        _write_json(out / rel, scene_json(name))
        written[rel] = out / rel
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
