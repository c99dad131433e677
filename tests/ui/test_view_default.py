"""``morphplayer view`` without a scene opens the built-in scene and says how to open one's own."""
import numpy as np
import pytest

from morphplayer.cli import main


def test_view_without_a_scene_opens_the_built_in_scene(tmp_path, demo_scene, capsys):
    from PIL import Image
    out = tmp_path / "v.png"
    before = sorted(p.name for p in demo_scene.parent.iterdir())
    rc = main(["view", "--headless", "--size", "320x180", "--exit-after", "2", "--time", "3.4",
               "--screenshot", str(out)])
    err = capsys.readouterr().err
    assert rc == 0
    assert "opening the built-in demo scene" in err and "morphplayer view FILE.scene.json" in err
    img = np.asarray(Image.open(out))
    assert img.std() > 15          # characters drawn, not an empty window
    assert sorted(p.name for p in demo_scene.parent.iterdir()) == before   # nothing autosaved into the install
