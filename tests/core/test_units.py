"""Units and up axis (core/units.py): detection on real files, on the same
files turned and scaled (the rule is geometry, not the files' names), and
conversions that are exact similarities and round-trip to the file."""
from pathlib import Path
import warnings

import numpy as np
import pytest

from morphplayer.core.fk import motion_fk
from morphplayer.core.units import (Placement, from_canonical, into_file_frame, parse_units, parse_up,
                                    resolve, to_canonical, transform_mesh)
from morphplayer.io.load import load_motion, load_placed
from morphplayer.resources import assets_dir
from tests.conftest import data_file

ASSETS = assets_dir()


# --------------------------------------------------------------- real files
@pytest.mark.parametrize("rel, unit, up", [
    ("corpus/files/makehuman_mhx_walk1.bvh", "dm", "Z"),      # MakeHuman: Z up, -Y forward, decimetres
    ("corpus/files/makehuman_default_tpose.bvh", "dm", "Z"),  # its one frame is folded: the rest decides
    ("corpus/files/cmu_dazfriendly_03_03.bvh", "cm", "Y"),
    ("corpus/files/secondlife_bento_tower.bvh", "inch", "Y"),
    ("corpus/files/pybvh_xsens_style_test2.bvh", "cm", "Y"),
    ("corpus/files/bvhtoolbox_walk01.bvh", "cm", "Y"),
    ("bvh/01_01.bvh", "cmu", "Y"), ("bvh/02_01.bvh", "cmu", "Y"), ("bvh/07_01.bvh", "cmu", "Y"),
    ("bvh/09_01.bvh", "cmu", "Y"), ("bvh/cmu_12_01_walk.bvh", "cmu", "Y"),
    ("gltf/Fox.glb", "m", "Y"), ("gltf/CesiumMan.glb", "m", "Y"), ("gltf/RiggedFigure.glb", "m", "Y"),
    ("corpus/files/quaternius_horse.glb", "m", "Y"), ("corpus/files/quaternius_shark.glb", "m", "Y"),
    ("corpus/files/quaternius_spider.glb", "m", "Y"), ("corpus/files/kaykit_rig_medium.glb", "m", "Y"),
])
def test_auto_on_real_files(rel, unit, up):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, _, p = load_placed(data_file(rel))
    assert (p.unit, p.up) == (unit, up), p.summary()
    assert p.note  # says why


@pytest.mark.parametrize("name, kind", [("human.bvh", "biped"), ("dog.bvh", "quadruped"),
                                        ("human.glb", "biped"), ("dog.glb", "quadruped")])
def test_builtin_assets_are_metres_y_up_and_untouched(name, kind):
    m, _, p = load_placed(ASSETS / name)
    assert p.identity and (p.unit, p.up, p.kind) == ("m", "Y", kind), p.summary()
    assert m is load_motion(ASSETS / name) or m.skeleton.names == load_motion(ASSETS / name).skeleton.names


def test_corpus_labels_agree_where_they_name_a_unit():
    """Every corpus file that loads, against its label's up axis (and unit where
    the label names one we have): a check of the rule, not a fit to it."""
    import json
    labels = sorted((Path(str(data_file("corpus/labels")))).glob("*.json"))
    wrong, n = [], 0
    for lab in labels:
        d = json.loads(lab.read_text())
        f = lab.parent.parent / d["file"]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                _, _, p = load_placed(f)
        except Exception:  # noqa: BLE001 - files the loader refuses are another item's
            continue
        n += 1
        exp_unit = d["units_guess"] if d["units_guess"] in ("m", "cm", "inch") else None
        if p.up != d["up_axis"] or (exp_unit and p.unit != exp_unit):
            wrong.append((lab.stem, p.unit, p.up, d["units_guess"], d["up_axis"]))
    assert n >= 17 and not wrong, wrong


def _turned_and_scaled(motion, scale, up):
    """The clip as a file with another convention would hold it."""
    p = Placement(scale, "x", up, file_skeleton=None)
    return into_file_frame(motion, p)


@pytest.mark.parametrize("name", ["human.bvh", "dog.bvh"])
@pytest.mark.parametrize("scale, unit", [(0.01, "cm"), (0.0254, "inch"), (0.1, "dm")])
def test_auto_finds_a_known_clip_turned_z_up_and_rescaled(name, scale, unit):
    m = load_motion(ASSETS / name)
    f = _turned_and_scaled(m, scale, "Z")
    p = resolve(f)
    assert (p.unit, p.up) == (unit, "Z"), p.summary()
    # and converting back gives the metre clip again
    back = to_canonical(f, p)
    assert np.abs(motion_fk(back)[1] - motion_fk(m)[1]).max() < 1e-9 * m.skeleton.size()


def test_cmu_clip_turned_z_up_is_found():
    m = load_motion(data_file("bvh/02_01.bvh"))
    f = into_file_frame(m, Placement(1.0, "cmu-ish", "Z"))
    assert resolve(f, units=1.0).up == "Z"


# --------------------------------------------------------------- conversion
def test_conversion_is_a_similarity_of_every_world_pose():
    src = load_motion(data_file("corpus/files/makehuman_mhx_walk1.bvh"))
    p = Placement(0.1, "dm", "Z", file_skeleton=src.skeleton)
    m = to_canonical(src, p)
    T = p.matrix()
    wr0, wp0 = motion_fk(src)
    wr1, wp1 = motion_fk(m)
    assert np.abs(wp1 - wp0 @ T[:3, :3].T).max() < 1e-12 * 20
    # BVH identity rest rotations stay identity (q' = R q R^-1)
    assert np.allclose(m.skeleton.rest_rot, [1, 0, 0, 0])
    # the converted numbers are metres; the file's own unit is the placement's
    assert m.skeleton.unit == "m" and m.skeleton.scale_to_m == 1.0 and p.unit == "dm"
    back = into_file_frame(m, p)
    assert back.skeleton.unit == "dm" and back.skeleton.scale_to_m == pytest.approx(0.1)


def test_round_trip_is_the_file_skeleton_exactly():
    src = load_motion(data_file("corpus/files/makehuman_mhx_walk1.bvh"))
    m, _, p = load_placed(data_file("corpus/files/makehuman_mhx_walk1.bvh"))
    back = from_canonical(m, p)
    assert back.skeleton is p.file_skeleton
    assert np.array_equal(back.skeleton.offsets, src.skeleton.offsets)
    assert np.abs(back.root_pos - src.root_pos).max() < 1e-12 * 20
    d = np.minimum(np.abs(back.local_rot - src.local_rot).max(-1), np.abs(back.local_rot + src.local_rot).max(-1))
    assert d.max() < 1e-12


def test_deferred_rotations_stay_deferred():
    from morphplayer.core.motion import DeferredRotations
    m, _, p = load_placed(data_file("corpus/files/makehuman_mhx_walk1.bvh"))
    fresh = to_canonical(load_motion(data_file("corpus/files/makehuman_mhx_walk1.bvh")), p)
    assert isinstance(fresh.__dict__["local_rot"], DeferredRotations)
    assert np.allclose(fresh.local_rot, m.local_rot)


def test_mesh_follows_the_skeleton():
    """Skinning the converted mesh on the converted pose gives T times the
    original skinned vertices (``IB' = T IB T^-1``, ``v' = T v``)."""
    from morphplayer.core.skinning import skin_vertices, skinning_matrices
    from morphplayer.io.gltf import read_gltf
    asset = read_gltf(ASSETS / "human.glb")
    m = next(iter(asset.animations.values()))
    p = Placement(0.01, "cm", "Z", file_skeleton=m.skeleton)
    mesh2 = transform_mesh(asset.mesh, p)
    m2 = to_canonical(m, p)
    idx = np.array([m.skeleton.index[n] for n in asset.mesh.skeleton.names])
    wr, wp = motion_fk(m.slice(3, 4))
    wr2, wp2 = motion_fk(m2.slice(3, 4))
    v = skin_vertices(asset.mesh, skinning_matrices(wr[:, idx], wp[:, idx], asset.mesh.inverse_bind))
    v2 = skin_vertices(mesh2, skinning_matrices(wr2[:, idx], wp2[:, idx], mesh2.inverse_bind))
    T = p.matrix()
    assert np.abs(v2 - v @ T[:3, :3].T).max() < 1e-5 * asset.mesh.size() * 0.01


def test_parsing():
    assert parse_units("auto") == "auto" and parse_units("cm") == ("cm", 0.01)
    assert parse_units(0.0254) == ("inch", 0.0254) and parse_units("0.5") == ("x0.5", 0.5)
    assert parse_up("z") == "Z" and parse_up("auto") == "auto"
    for bad in ("furlong", "-1", "0", "nan"):
        with pytest.raises(ValueError):
            parse_units(bad)
    with pytest.raises(ValueError):
        parse_up("X")


def test_explicit_settings_win():
    m = load_motion(data_file("bvh/02_01.bvh"))
    p = resolve(m, units="inch", up="Y")
    assert (p.unit, p.scale, p.up, p.note) == ("inch", 0.0254, "Y", "")


@pytest.mark.parametrize("rel", ["corpus/files/quaternius_horse.glb", "corpus/files/quaternius_frog.glb",
                                 "corpus/files/quaternius_mech_stan.glb", "corpus/files/bvhtoolbox_walk01.bvh",
                                 "corpus/files/cmu_dazfriendly_03_03.bvh"])
def test_up_axis_of_real_clips_turned_z_up(rel):
    """The same real clip held Z up (as a Blender export would), with no
    declared convention: the floor of its motion still says which way is up.
    (Not the Khronos Fox: its front-paw joints stand 11% of its height above
    the floor its mesh touches, so its joints show no floor; as a glTF it is
    Y up by declaration.)"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = load_motion(data_file(rel))
    assert resolve(m, units=1.0).up == "Y"
    assert resolve(into_file_frame(m, Placement(1.0, "x", "Z")), units=1.0).up == "Z"
