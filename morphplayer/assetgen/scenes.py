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

SCENES = {
    "dog-to-man": {
        "version": 1, "name": "dog-to-man",
        "description": "a walking dog morphs into a walking man (the paper's third result)",
        "a": {"motion": "../dog.glb#Walk", "mesh": "../dog.glb"},
        "b": {"motion": "../human.glb#Walk", "mesh": "../human.glb"},
        "map": "../dog_to_human.map.json",
        "transition": {"at": "auto", "length": 1.5, "curve": "smoothstep"},
        "camera": {"follow": True}},
    "dog-on-man": {
        "version": 1, "name": "dog-on-man",
        "description": "the dog's walk retargeted onto the man, beside the dog (the paper's first result)",
        "a": {"motion": "../dog.glb#Walk", "name": "dog"},
        "b": {"motion": "../human.glb#Walk", "name": "man",
              "retarget": {"from": "../dog.glb#Walk", "map": "../dog_to_human.map.json"}},
        "camera": {"follow": True}},
    "shark-on-man": {
        "version": 1, "name": "shark-on-man",
        "description": "the shark's swim on the man, beside the shark: his two legs follow its tail "
                       "(the paper's second result)",
        "a": {"motion": "../shark.glb#Swim", "name": "shark"},
        "b": {"motion": "../human.glb#Walk", "name": "man",
              "retarget": {"from": "../shark.glb#Swim", "map": "../shark_to_human.map.json"}},
        "camera": {"follow": True}},
    "man-on-shark": {
        "version": 1, "name": "man-on-shark",
        "description": "the man's walk on the shark, beside the man: its tail follows both his legs",
        "a": {"motion": "../human.glb#Walk", "name": "man"},
        "b": {"motion": "../shark.glb#Swim", "name": "shark",
              "retarget": {"from": "../human.glb#Walk", "map": "../human_to_shark.map.json"}},
        "camera": {"follow": True}},
}


def scene_json(name: str) -> str:
    """The text of built-in scene ``name``: JSON, two-space indent, final newline."""
    return json.dumps(SCENES[name], indent=2) + "\n"
