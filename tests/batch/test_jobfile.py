"""Job files and task keys (no Dask needed): parsing, errors with lines,
globs, keys that follow file contents and options, the manifest's rules."""
import json
import os
import shutil

import pytest

from morphplayer.batch.jobfile import job_from_dict, read_job
from morphplayer.batch.manifest import Manifest
from morphplayer.batch.tasks import expand
from morphplayer.errors import InputError
from tests.conftest import data_file


@pytest.fixture
def lib(tmp_path):
    """A small library copied from the real data (copies: the test edits them)."""
    src = tmp_path / "clips"
    src.mkdir()
    for n in ("09_01.bvh", "02_03.bvh"):
        shutil.copy(data_file(f"bvh/{n}"), src / n)
    tgt = tmp_path / "chars"
    tgt.mkdir()
    shutil.copy(data_file("corpus/files/quaternius_knight.glb"), tgt / "knight.glb")
    shutil.copy(data_file("corpus/files/makehuman_mhx_walk1.bvh"), tgt / "mh.bvh")
    return tmp_path


def test_yaml_job_globs_and_outputs(lib):
    (lib / "job.yaml").write_text("out: res\nsources: ['clips/*.bvh']\ntargets: ['chars/*']\n"
                                  "outputs: [bvh, glb, sheet]\nsize: 64x48\n")
    job = read_job(lib / "job.yaml")
    assert job.out == (lib / "res").resolve()
    assert [os.path.basename(s) for s in job.sources] == ["02_03.bvh", "09_01.bvh"]
    tasks = expand(job)
    assert [t.id for t in tasks] == ["02_03__knight", "02_03__mh", "09_01__knight", "09_01__mh"]
    # OUT.glb is the target's glTF plus the clip: asked of the glTF target only
    assert {t.id: t.outputs for t in tasks}["02_03__mh"] == ("bvh", "sheet")
    assert {t.id: t.outputs for t in tasks}["02_03__knight"] == ("bvh", "glb", "sheet")
    assert all(t.map == "suggest" and t.folder == str(job.out / t.id) for t in tasks)


def test_json_job_and_map_template(lib):
    doc = {"out": "res", "sources": ["clips/09_01.bvh"], "targets": ["chars/mh.bvh"],
           "map": "maps/{source}__{target}.json", "transitions": [{"a": "clips/09_01.bvh", "b": "clips/02_03.bvh",
                                                                     "map": "suggest"}]}
    (lib / "job.json").write_text(json.dumps(doc))
    tasks = expand(read_job(lib / "job.json"))
    assert tasks[0].map == str(lib / "maps" / "09_01__mh.json")
    assert (tasks[1].kind, tasks[1].id, tasks[1].map) == ("transition", "09_01__02_03__morph", "suggest")


@pytest.mark.parametrize("text, line, words", [
    ("out: r\nsources: [clips/*.bvh]\ntargets: [chars/mh.bvh]\noutptus: [bvh]\n", 4, "unknown key 'outptus'"),
    ("out: r\nsources: [clips/*.fbx]\ntargets: [chars/mh.bvh]\n", 2, "matches no file"),
    ("out: r\nsources: [clips/*.bvh]\ntargets: [chars/none.bvh]\n", 3, "no such file"),
    ("out: r\nsources: [clips/*.bvh]\ntargets: [chars/mh.bvh]\noutputs: [bvh, gif]\n", 4, "outputs must be"),
    ("out: r\nsources: [clips/*.bvh]\ntargets: [chars/mh.bvh]\nsize: 10\n", 4, "size"),
    ("out: r\nsources: [clips/*.bvh\ntargets: x\n", 3, "not YAML"),
])
def test_bad_job_names_file_and_line(lib, text, line, words):
    (lib / "job.yaml").write_text(text)
    with pytest.raises(InputError) as e:
        read_job(lib / "job.yaml")
    assert e.value.path == str(lib / "job.yaml") and e.value.line == line and words in e.value.message


def test_keys_follow_contents_and_options(lib):
    doc = {"out": "res", "sources": ["clips/*.bvh"], "targets": ["chars/mh.bvh"]}
    keys = lambda d: {t.id: t.key for t in expand(job_from_dict(d, lib))}
    k0 = keys(doc)
    assert keys(doc) == k0                                   # stable
    os.utime(lib / "clips" / "09_01.bvh", (1, 1))           # a touch is no change
    assert keys(doc) == k0
    with open(lib / "clips" / "09_01.bvh", "a") as f:       # an edit is
        f.write("\n")
    k1 = keys(doc)
    assert k1["09_01__mh"] != k0["09_01__mh"] and k1["02_03__mh"] == k0["02_03__mh"]
    k2 = keys({**doc, "size": "64x48"})
    assert all(k2[i] != k1[i] for i in k1)                  # the sheet's size shapes the outputs
    k3 = keys({**doc, "units": "cm,auto"})
    assert all(k3[i] != k1[i] for i in k1)
    (lib / "gold" / "09_01__mh").mkdir(parents=True)        # a golden's files are inputs too
    (lib / "gold" / "09_01__mh" / "retarget.bvh").write_text("a")
    g1 = keys({**doc, "golden": "gold"})
    (lib / "gold" / "09_01__mh" / "retarget.bvh").write_text("b")
    g2 = keys({**doc, "golden": "gold"})
    assert g2["09_01__mh"] != g1["09_01__mh"] and g2["02_03__mh"] == g1["02_03__mh"] != k1["02_03__mh"]


def test_manifest_drops_a_torn_line_and_checks_outputs(tmp_path):
    class T:
        id, key, folder = "a__b", "k1", str(tmp_path / "a__b")
    (tmp_path / "a__b").mkdir()
    (tmp_path / "a__b" / "x.bvh").write_text("12345")
    rec = {"id": "a__b", "key": "k1", "status": "ok", "outputs": [{"path": "x.bvh", "bytes": 5, "sha256": "-"}]}
    (tmp_path / "manifest.jsonl").write_text(json.dumps(rec) + "\n" + '{"id": "c__d", "key": "k')  # killed mid-line
    m = Manifest(tmp_path)
    assert m.dropped == 1 and m.done(T) == rec
    # rewritten whole: the next append starts on a line of its own
    assert (tmp_path / "manifest.jsonl").read_text().endswith("}\n")
    m.append({"id": "e__f", "key": "k2", "status": "failed", "outputs": [], "error": "x"})
    m.close()
    assert [json.loads(l)["id"] for l in (tmp_path / "manifest.jsonl").read_text().splitlines()] == ["a__b", "e__f"]
    T.key = "k2"
    assert m.done(T) is None                                 # other inputs or options
    T.key = "k1"
    (tmp_path / "a__b" / "x.bvh").write_text("1234")
    assert m.done(T) is None                                 # an output changed or cut short
    T.id, T.key = "e__f", "k2"
    assert m.done(T)["status"] == "failed" and m.done(T, retry_failed=True) is None
