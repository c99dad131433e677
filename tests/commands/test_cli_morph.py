"""``--morph surface|dissolve`` (render, view) and the scene's ``"morph"`` key:
surface by default where both characters have meshes; one-line errors
where it cannot be had."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from PIL import Image

from morphplayer.cli import main
from morphplayer.io.scene import format_scene, parse_scene, read_scene
from morphplayer.player.scene import load_session
from morphplayer.resources import assets_dir

SCENE = assets_dir() / "demo.scene.json"


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    _, err = capsys.readouterr()
    return rc, err


def _mid_frames(tmp_path, name, *extra, scene=SCENE):
    """Frame 0 (before the window) and frame 1 (its middle), 160x90."""
    s = load_session(SCENE)
    mid = sum(s.window) / 2
    out = tmp_path / name
    rc = main(["render", str(scene), "-o", str(out), "--size", "160x90", "--frames", "2", "--fps", str(1.0 / mid),
               "--no-contact-sheet", "-q", *extra])
    assert rc == 0
    return [np.asarray(Image.open(out / f"frame_{k:05d}.png"), np.int64) for k in (0, 1)]


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("morph")
    return {k: _mid_frames(tmp, k, *a) for k, a in
            (("default", ()), ("surface", ("--morph", "surface")), ("dissolve", ("--morph", "dissolve")))}


def test_surface_is_the_default_and_differs_from_dissolve_only_inside(renders):
    assert all(np.array_equal(a, b) for a, b in zip(renders["default"], renders["surface"]))
    # the dog alone: the same picture within the golden tolerance (float rounding)
    from morphplayer.render.golden import compare_images
    c = compare_images(renders["surface"][0].astype(np.uint8), renders["dissolve"][0].astype(np.uint8))
    assert c.ok, c.message
    assert np.abs(renders["surface"][1] - renders["dissolve"][1]).mean() > 0.5  # the morph


def _copy_demo(tmp_path, **changes):
    for f in ("dog.glb", "human.glb", "dog.bvh", "human.bvh", "dog_to_human.map.json"):
        shutil.copy(assets_dir() / f, tmp_path / f)
    doc = json.loads(SCENE.read_text())
    doc.update(changes)
    p = tmp_path / "t.scene.json"
    p.write_text(json.dumps(doc))
    return p


def test_scene_key_chooses_and_the_option_wins(tmp_path, renders):
    p = _copy_demo(tmp_path, morph="dissolve")
    assert read_scene(p).morph == "dissolve"
    got = _mid_frames(tmp_path, "key", scene=p)
    assert np.array_equal(got[1], renders["dissolve"][1])
    got = _mid_frames(tmp_path, "opt", "--morph", "surface", scene=p)
    assert np.array_equal(got[1], renders["surface"][1])


def test_scene_key_round_trips_and_bad_values_are_refused(tmp_path, capsys):
    p = _copy_demo(tmp_path, morph="surface")
    spec = read_scene(p)
    assert parse_scene(format_scene(spec), p).morph == "surface"
    assert read_scene(_copy_demo(tmp_path)).morph is None
    p = _copy_demo(tmp_path, morph="melt")
    rc, err = run(capsys, "render", p, "-o", tmp_path / "x", "-q", "--frames", "1")
    assert rc == 2 and err.startswith("morphplayer: ") and "morph" in err and len(err.strip().splitlines()) == 1


def test_surface_needs_two_meshes_and_linear_skinning(tmp_path, capsys):
    p = _copy_demo(tmp_path, a={"motion": "dog.bvh"}, b={"motion": "human.bvh"})
    rc, err = run(capsys, "render", p, "-o", tmp_path / "x", "-q", "--frames", "1", "--morph", "surface")
    assert rc == 2 and "--morph" in err and "mesh on both" in err, err
    assert not (tmp_path / "x").exists()
    # skeletons only: the default is the dissolve (the meta-skeleton drawn), no error
    rc, err = run(capsys, "render", p, "-o", tmp_path / "y", "-q", "--frames", "1", "--no-contact-sheet")
    assert rc == 0, err
    rc, err = run(capsys, "render", SCENE, "-o", tmp_path / "z", "-q", "--frames", "1", "--morph", "surface",
                  "--skinning", "dual_quaternion")
    assert rc == 2 and "linear" in err, err
    rc, err = run(capsys, "render", SCENE, "-o", tmp_path / "q", "-q", "--frames", "1", "--no-contact-sheet",
                  "--skinning", "dual_quaternion")
    assert rc == 0, err                       # default under DQ: the dissolve


def test_view_headless_takes_the_choice(tmp_path, capsys):
    for kind in ("dissolve", "surface"):
        shot = tmp_path / f"{kind}.png"
        rc, err = run(capsys, "view", SCENE, "--headless", "--exit-after", "2", "--morph", kind,
                      "--screenshot", shot, "--time", "3.3", "--size", "320x180")
        assert rc == 0, err
        assert shot.exists()
    a, b = (np.asarray(Image.open(tmp_path / f"{k}.png"), np.int64) for k in ("dissolve", "surface"))
    assert np.abs(a - b).mean() > 0.05
