"""render/png.py: GL readback bytes to a PNG file."""
import numpy as np
from PIL import Image

from morphplayer.render.png import save_readback_png


def test_readback_png_flips_rows_and_keeps_every_pixel(tmp_path):
    rng = np.random.default_rng(3)
    top_first = rng.integers(0, 256, size=(5, 7, 3), dtype=np.uint8)
    data = top_first[::-1].tobytes()            # GL reads the bottom row first
    p = save_readback_png(tmp_path / "sub" / "shot.png", data, (7, 5))
    assert p == tmp_path / "sub" / "shot.png"
    with Image.open(p) as im:
        assert im.mode == "RGB" and im.size == (7, 5)
        assert np.array_equal(np.asarray(im), top_first)
    assert [f.name for f in p.parent.iterdir()] == ["shot.png"]   # no temporary left
