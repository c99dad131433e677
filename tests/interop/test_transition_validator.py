"""``transition -o OUT.glb`` with both meshes: no Khronos glTF-Validator error
or warning (skips where node or the validator is missing, see
test_validator.py)."""
import pytest

from morphplayer.cli import main
from tests.conftest import ROOT, data_file
from tests.interop import test_validator as _tv

pytestmark = pytest.mark.filterwarnings("ignore")
validate = _tv.validate   # the validator fixture (skips without node or the package)


def test_transition_glb_with_meshes_is_valid(tmp_path, validate):
    out = tmp_path / "t.glb"
    assert main(["transition", f"{data_file('gltf/Fox.glb')}#Walk", str(data_file("gltf/CesiumMan.glb")),
                 "--map", str(ROOT / "tests" / "data" / "map_fox_cesiumman.json"), "-o", str(out), "--quiet"]) == 0
    assert validate(out) == set()
