"""Mapping file: round trip, line numbers in errors, malformed files."""
import json

import numpy as np
import pytest

from morphplayer.core.correspondence import Mapping, MappingError, bind_mapping
from morphplayer.core.skeleton import Skeleton
from morphplayer.errors import InputError
from morphplayer.io.mapfile import format_mapfile, parse_mapfile, read_mapfile, write_mapfile

SKEL = Skeleton(["Hips", "Spine", "Head", "LeftArm"], [-1, 0, 1, 1],
                np.array([[0, 0, 0], [0, 1, 0], [0, 1, 0], [1, 0, 0.0]]))


def test_roundtrip(tmp_path):
    m = Mapping([["Hips", "Hips"], ["Spine", "Spine"], ["Head", "Head"]], twist={"Head": 90.0, "Spine": -12.5},
                source="dog.bvh", target="man.bvh", confidence=(1.0, 0.5, 0.25))
    p = tmp_path / "m.json"
    write_mapfile(p, m)
    r = read_mapfile(p)
    assert r.pairs == m.pairs and r.twist == m.twist and r.source == "dog.bvh" and r.target == "man.bvh"
    assert r.confidence == m.confidence and r.path == str(p)
    # one pair a line, so the line numbers point at pairs
    text = p.read_text()
    for k, (a, b) in enumerate(m.pairs):
        assert json.dumps([a, b]) in text.splitlines()[r.lines[k] - 1]
    assert json.loads(text)["pairs"] == [list(x) for x in m.pairs]
    assert not [q for q in tmp_path.iterdir() if q.name != "m.json"]  # atomic: no temp file left


def test_minimal_file_and_design_example():
    m = parse_mapfile('{"pairs": [["Hips", "Hips"]]}')
    assert m.pairs == (("Hips", "Hips"),) and m.twist == {} and m.source is None and m.lines == (1,)
    text = ('{"source": "dog.bvh", "target": "man.bvh",\n "pairs": [["Hips", "Hips"], ["Spine", "LowerBack"],\n'
            '   ["LeftArm", "LeftArm"]],\n "twist": {"LeftHand": 90.0}}')
    m = parse_mapfile(text, "d.json")
    assert m.lines == (2, 2, 3) and m.twist == {"LeftHand": 90.0} and m.twist_lines == {"LeftHand": 4}


def test_bind_error_names_file_and_pair_line(tmp_path):
    p = tmp_path / "m.json"
    p.write_text('{\n  "pairs": [\n    ["Hips", "Hips"],\n    ["Spine", "Spine"],\n    ["Head", "Haed"]\n  ]\n}\n')
    with pytest.raises(MappingError) as ei:
        bind_mapping(read_mapfile(p), SKEL, SKEL)
    assert str(ei.value).startswith(f"{p}:5: pair 3 ['Head', 'Haed']") and "did you mean 'Head'" in str(ei.value)
    p.write_text('{"pairs": [["Hips", "Hips"], ["Spine", "Spine"]],\n "twist": {\n "Head": 4}}')
    with pytest.raises(MappingError) as ei:
        bind_mapping(read_mapfile(p), SKEL, SKEL)
    assert str(ei.value).startswith(f"{p}:3: twist for 'Head'")


@pytest.mark.parametrize("text, line, what", [
    ('{"pairs": [["Hips", "Hips"],\n ["Spine" "Spine"]]}', 2, "not valid JSON"),
    ('', 1, "file is empty (expected a JSON object)"),
    (' \n\t\n', 1, "file is empty"),
    ('[["Hips", "Hips"]]', 1, "expected a JSON object"),
    ('{"twist": {}}', 1, 'no "pairs"'),
    ('{\n"pairs": {"Hips": "Hips"}}', 2, "must be a list"),
    ('{"pairs": [\n ["Hips", "Hips"],\n ["Spine"],\n ["Head", "Head"]]}', 3, "pair 2 must be"),
    ('{"pairs": [\n ["Hips", 3]]}', 2, "pair 1 must be"),
    ('{"pairs": [\n ["Hips", ""]]}', 2, "empty joint name"),
    ('{"pairs": [["Hips", "Hips"]],\n "twist": {\n  "Hips": "ninety"}}', 3, "finite number"),
    ('{"pairs": [["Hips", "Hips"]],\n "twist": [1]}', 2, '"twist" must be an object'),
    ('{"pairs": [["Hips", "Hips"]], "source": 3}', 1, '"source" must be'),
    ('{"pairs": [["Hips", "Hips"]],\n "confidence": [0.5, 0.5]}', 2, '"confidence"'),
])
def test_malformed(tmp_path, text, line, what):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(InputError) as ei:
        read_mapfile(p)
    e = ei.value
    assert e.line == line and what in e.message and e.path == str(p), str(e)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_mapfile(tmp_path / "nope.json")
    p = tmp_path / "b.json"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="not UTF-8"):
        read_mapfile(p)


def test_format_is_valid_json_without_optional_keys():
    text = format_mapfile(Mapping([["a", "b"]]))
    assert json.loads(text) == {"pairs": [["a", "b"]]}
    assert json.loads(format_mapfile(Mapping([]))) == {"pairs": []}
