"""The built-in scenes: the paper's three results, ``assets/scenes/NAME.scene.json``.

- ``dog-to-man``: the walking dog morphs into the walking man (the default
  of ``morphplayer demo``; the same scene as ``assets/demo.scene.json``);
- ``dog-on-man``: the dog's walk retargeted onto the man, beside the dog;
- ``shark-on-man``: the shark's swim retargeted onto the man, beside the
  shark: the man's two legs follow the shark's tail (one source joint
  driving two target joints);
- ``man-on-shark``: the other way round, the man's walk on the shark: its
  tail follows both legs (two source joints sharing one target joint).

Scene files name the characters in the assets folder above them
(``../dog.glb``), which a scene inside the built-in assets folder may do
(:func:`morphplayer.io.scene.scene_root`).  ``name`` and ``description``
are what ``morphplayer demo --list`` prints.
"""
from __future__ import annotations

import json

__all__ = ["SCENES", "scene_json", "DEFAULT_SCENE"]

DEFAULT_SCENE = "dog-to-man"


def _side_by_side(name: str, description: str, source, target, map_path: str) -> dict:
    """A retarget scene: ``source`` ``(name, clip)`` plays its own clip, and
    ``target`` ``(name, clip)`` beside it plays the source's clip through
    ``map_path`` (the target's own clip gives its skeleton)."""
    return {"version": 1, "name": name, "description": description,
            "a": {"motion": source[1], "name": source[0]},
            "b": {"motion": target[1], "name": target[0], "retarget": {"from": source[1], "map": map_path}},
            "camera": {"follow": True}}

SCENES = {
    "dog-to-man": {
        "version": 1, "name": "dog-to-man",
        "description": "a walking dog morphs into a walking man (the paper's third result)",
        "a": {"motion": "../dog.glb#Walk", "mesh": "../dog.glb"},
        "b": {"motion": "../human.glb#Walk", "mesh": "../human.glb"},
        "map": "../dog_to_human.map.json",
        "transition": {"at": "auto", "length": 1.5, "curve": "smoothstep"},
        "camera": {"follow": True}},
    "dog-on-man": _side_by_side(
        "dog-on-man", "the dog's walk retargeted onto the man, beside the dog (the paper's first result)",
        ("dog", "../dog.glb#Walk"), ("man", "../human.glb#Walk"), "../dog_to_human.map.json"),
    "shark-on-man": _side_by_side(
        "shark-on-man", "the shark's swim on the man, beside the shark: his two legs follow its tail "
                        "(the paper's second result)",
        ("shark", "../shark.glb#Swim"), ("man", "../human.glb#Walk"), "../shark_to_human.map.json"),
    "man-on-shark": _side_by_side(
        "man-on-shark", "the man's walk on the shark, beside the man: its tail follows both his legs",
        ("man", "../human.glb#Walk"), ("shark", "../shark.glb#Swim"), "../human_to_shark.map.json"),
}


def scene_json(name: str) -> str:
    """The text of built-in scene ``name``: JSON, two-space indent, final newline."""
    return json.dumps(SCENES[name], indent=2) + "\n"
