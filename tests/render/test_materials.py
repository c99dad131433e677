"""Each material run of a skinned mesh is drawn with its own colour and
texture (loader side: tests/io/test_gltf_materials.py)."""
from __future__ import annotations

import numpy as np

from tests.render.scenes import load_scene
from tests.conftest import data_file
from tests.io.test_gltf_materials import split_cesium_man
from tests.render.scenes import scene_image


def _blue_share(im):
    """Share of pixels of a saturated blue (the sky and ground are greyish)."""
    im = im.astype(int)
    return float(np.mean((im[..., 2] > 1.6 * im[..., 0] + 20) & (im[..., 2] > 1.6 * im[..., 1] + 20)))


def _green_share(im):
    """Share of pixels of the green of CesiumMan's texture stripes."""
    im = im.astype(int)
    return float(np.mean((im[..., 1] > im[..., 0] + 15) & (im[..., 1] > im[..., 2])))


def test_each_part_is_drawn_with_its_material(renderer, snapshot, tmp_path):
    """CesiumMan cut in two at half its triangles, the second half blue and
    untextured: blue shows where the one-material CesiumMan has none, and
    the textured half still shows its texture's green stripes."""
    out = tmp_path / "two.glb"
    split_cesium_man(out)
    imgs = [scene_image(renderer, snapshot, load_scene(str(p)), 0.5) for p in (data_file("gltf/CesiumMan.glb"), out)]
    blue = [_blue_share(im) for im in imgs]
    green = [_green_share(im) for im in imgs]
    assert blue[0] < 1e-4 and blue[1] > 0.004, blue
    assert green[0] > 0.001 and green[1] > 0.3 * green[0], green
