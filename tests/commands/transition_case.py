"""The CMU walk -> run transition both the GLB and the FBX output tests write:
02_01 into 02_03 through an identity map, window 120:40, 0.5 s, metres, Y up."""
from morphplayer.core.correspondence import identity_mapping
from morphplayer.io.bvh import read_bvh
from morphplayer.io.mapfile import write_mapfile
from tests.conftest import data_file


def walk_run_args(tmp_path) -> list:
    """``transition`` argv (no ``-o``), its identity map written under ``tmp_path``."""
    walk, run_ = data_file("bvh/02_01.bvh"), data_file("bvh/02_03.bvh")
    mp = tmp_path / "id.json"
    write_mapfile(mp, identity_mapping(read_bvh(walk).skeleton))
    return ["transition", str(walk), str(run_), "--map", str(mp), "--at", "120:40", "--length", "0.5",
            "--units", "m", "--up", "Y", "--quiet"]
