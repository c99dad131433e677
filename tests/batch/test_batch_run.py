"""``morphplayer batch`` on a LocalCluster of 2 workers on the real data: a
failing input among good ones, outputs identical to the commands', the
index page and its images, a rerun that does nothing, golden comparison
(thread workers), and a run killed mid-way (a real subprocess) that resumes.
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="the batch extra (Dask distributed) is not installed")

from morphplayer.batch.jobfile import job_from_dict  # noqa: E402
from morphplayer.batch.runner import run_batch  # noqa: E402
from morphplayer.batch.tasks import file_hash  # noqa: E402
from morphplayer.cli import main  # noqa: E402
from tests.conftest import ROOT, data_file  # noqa: E402

SIZE = "96x64"   # small frames: the tests check files and plumbing, not looks


def _egl_or_skip():
    from morphplayer.render.context import GLUnavailable, create_headless_context
    try:
        create_headless_context().release()
    except GLUnavailable as e:
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """One batch: 2 clips + a truncated BVH onto a glTF character and a BVH
    skeleton, plus a transition pair."""
    _egl_or_skip()
    d = tmp_path_factory.mktemp("batch")
    (d / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n")
    doc = {"out": str(d / "out"), "size": SIZE, "outputs": ["bvh", "glb", "sheet"],
           "sources": [str(data_file("bvh/09_01.bvh")), str(data_file("bvh/02_03.bvh")), str(d / "broken.bvh")],
           "targets": [str(data_file("corpus/files/quaternius_knight.glb")),
                       str(data_file("corpus/files/makehuman_mhx_walk1.bvh"))],
           "transitions": [{"a": str(data_file("bvh/02_01.bvh")), "b": str(data_file("bvh/07_01.bvh"))}]}
    job = job_from_dict(doc, d)
    res = run_batch(job, workers=2, quiet=True)
    return d, doc, job, res


def test_failing_input_fails_its_tasks_only(first_run):
    d, _, _, res = first_run
    assert res["tasks"] == 7 and res["ran"] == 7 and res["workers"] == 2
    assert sorted(f["id"] for f in res["failures"]) == ["broken__makehuman_mhx_walk1", "broken__quaternius_knight"]
    for f in res["failures"]:   # the loader's one line: FILE:LINE: what
        assert f["error"].startswith(f"{d / 'broken.bvh'}:") and "\n" not in f["error"]
    assert res["ok"] == 5 and res.exit_code == 1
    assert json.loads((d / "out" / "summary.json").read_text())["failures"] == res["failures"]
    assert not any((d / "out" / f["id"]).glob("*") for f in res["failures"] if (d / "out" / f["id"]).exists())


def test_outputs_recorded_and_equal_to_the_commands(first_run, tmp_path):
    d, _, job, res = first_run
    out = d / "out"
    recs = {json.loads(l)["id"]: json.loads(l) for l in (out / "manifest.jsonl").read_text().splitlines()}
    for r in res["results"]:
        if r["status"] != "ok":
            continue
        for o in recs[r["id"]]["outputs"]:
            p = out / r["id"] / o["path"]
            assert p.stat().st_size == o["bytes"] and file_hash(p) == o["sha256"]
    names = {r["id"]: sorted(Path(o).name for o in r["outputs"]) for r in res["results"]}
    assert names["09_01__quaternius_knight"] == ["contact_sheet.png", "map.json", "retarget.bvh", "retarget.glb"]
    assert names["09_01__makehuman_mhx_walk1"] == ["contact_sheet.png", "map.json", "retarget.bvh"]
    assert names["02_01__07_01__morph"] == ["contact_sheet.png", "map.json", "transition.bvh",
                                            "transition.report.json"]
    # The batch runs the commands' own code: their files, byte for byte.
    task = out / "09_01__quaternius_knight"
    for kind in ("bvh", "glb"):
        mine = tmp_path / f"cli.{kind}"
        assert main(["retarget", str(data_file("bvh/09_01.bvh")), "--onto", job.targets[0],
                     "--map", str(task / "map.json"), "-o", str(mine), "--quiet"]) == 0
        assert mine.read_bytes() == (task / f"retarget.{kind}").read_bytes()
    morph = out / "02_01__07_01__morph"
    mine = tmp_path / "t.bvh"
    assert main(["transition", job.transitions[0][0], job.transitions[0][1], "--map", str(morph / "map.json"),
                 "-o", str(mine), "--quiet"]) == 0
    assert mine.read_bytes() == (morph / "transition.bvh").read_bytes()


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.rows = [], [], {}
        self._row = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a["src"])
        elif tag == "a":
            self.links.append(a["href"])
        elif tag == "tr" and "id" in a:
            self._row = a["id"]
            self.rows[self._row] = (a.get("class"), [])

    def handle_data(self, data):
        if self._row:
            self.rows[self._row][1].append(data)


def test_index_page_shows_every_sheet(first_run):
    from urllib.parse import unquote

    from PIL import Image
    d, _, _, res = first_run
    out = d / "out"
    page = _Page()
    page.feed((out / "index.html").read_text())
    sheets = sorted(f"{r['id']}/contact_sheet.png" for r in res["results"] if r["status"] == "ok")
    assert sorted(unquote(s) for s in page.imgs) == sheets
    for src in page.imgs + page.links:
        p = out / unquote(src)
        assert p.is_file()
    for src in page.imgs:
        with Image.open(out / unquote(src)) as im:
            im.load()
            assert im.size[0] >= 96 and im.size[1] >= 64
    assert set(page.rows) == {r["id"] for r in res["results"]}
    for f in res["failures"]:
        cls, text = page.rows[f["id"]]
        assert cls == "failed" and f["error"] in "".join(text)


def test_index_page_in_a_browser(first_run):
    """Opens the page in a real browser where Playwright and chromium are installed."""
    pw = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed (the page is parsed "
                                                           "and its images checked above)")
    d, _, _, res = first_run
    with pw.sync_playwright() as p:
        try:
            browser = p.chromium.launch()
        except Exception as e:  # noqa: BLE001
            pytest.skip(f"no chromium for Playwright: {e}")
        page = browser.new_page()
        page.goto((d / "out" / "index.html").as_uri())
        loaded = page.eval_on_selector_all("img", "els => els.map(e => e.complete && e.naturalWidth > 0)")
        browser.close()
    assert loaded and all(loaded)


def test_rerun_does_nothing(first_run):
    d, _, job, _ = first_run
    out = d / "out"
    before = {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in out.rglob("*") if p.is_file()}
    manifest = (out / "manifest.jsonl").read_bytes()
    t0 = time.perf_counter()
    res = run_batch(job, quiet=True)
    assert res["ran"] == 0 and res["skipped"] == 7 and res["workers"] == 0   # no cluster started
    assert res["ok"] == 5 and len(res["failures"]) == 2    # failures stay listed
    assert (out / "manifest.jsonl").read_bytes() == manifest
    for p, st in before.items():
        if p.name not in ("summary.json", "index.html", "manifest.jsonl"):
            assert (p.stat().st_mtime_ns, p.stat().st_size) == st, p
    assert time.perf_counter() - t0 < 30


def test_golden_comparison_on_grouped_thread_workers(first_run, tmp_path):
    d, doc, _, _ = first_run
    golden = tmp_path / "golden"
    shutil.copytree(d / "out", golden)
    # one golden sheet from another pair: that task must differ, the rest match
    shutil.copy(golden / "09_01__makehuman_mhx_walk1" / "contact_sheet.png",
                golden / "02_03__makehuman_mhx_walk1" / "contact_sheet.png")
    doc2 = {**doc, "sources": doc["sources"][:2], "transitions": [], "out": str(tmp_path / "out"),
            "golden": str(golden)}
    # groups of 3 pairs a Dask task: the same files (the golden is the ungrouped run)
    res = run_batch(job_from_dict(doc2, tmp_path), workers=2, threads=True, quiet=True, group=3)
    assert res["ok"] == 4 and res["failed"] == 0
    assert [g["id"] for g in res["golden_failures"]] == ["02_03__makehuman_mhx_walk1"]
    assert "contact_sheet.png" in res["golden_failures"][0]["message"] and res.exit_code == 1
    assert (tmp_path / "out" / "02_03__makehuman_mhx_walk1" / "contact_sheet.diff.png").is_file()
    ok = [r for r in res["results"] if r["id"] != "02_03__makehuman_mhx_walk1"]
    assert all(r["golden"]["ok"] and r["golden"]["checked"] == 2 for r in ok)


def test_killed_run_resumes(tmp_path):
    """Kill a real `morphplayer batch` (and its workers) once some tasks are
    recorded; the next run does only the rest, and leaves no temporary file."""
    _egl_or_skip()
    clips = [str(data_file(f"bvh/{n}")) for n in ("09_01.bvh", "02_03.bvh", "02_01.bvh", "07_01.bvh")]
    job = {"out": str(tmp_path / "out"), "size": SIZE, "sources": clips, "outputs": ["bvh", "sheet"],
           "targets": [str(data_file("corpus/files/quaternius_knight.glb")),
                       str(data_file("corpus/files/makehuman_mhx_walk1.bvh"))]}
    (tmp_path / "job.json").write_text(json.dumps(job))
    manifest = tmp_path / "out" / "manifest.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "morphplayer", "batch", str(tmp_path / "job.json"),
                             "--workers", "2", "-q"], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not (manifest.exists() and manifest.read_text().count("\n") >= 1):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no task finished in 120 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)   # the driver, its scheduler and worker processes
        proc.wait()
        proc.stderr.close()
    done = [json.loads(l)["id"] for l in manifest.read_text().splitlines() if l.endswith("}")]
    assert 1 <= len(done) < 8
    # resumed here, on thread workers (quicker to start than a second subprocess)
    res = run_batch(job_from_dict(job, tmp_path), workers=2, threads=True, quiet=True)
    assert res.exit_code == 0, res["failures"]
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert (s["ok"], s["skipped"], s["ran"]) == (8, len(done), 8 - len(done))
    assert {x["id"] for x in s["results"] if x["skipped"]} == set(done)
    assert not list((tmp_path / "out").rglob("*.tmp"))


def test_flags_instead_of_a_job_file(first_run, tmp_path, monkeypatch):
    """The command line alone makes the same job (paths relative to the current folder)."""
    d, _, _, _ = first_run
    monkeypatch.chdir(data_file("bvh/09_01.bvh").parent)
    rc = main(["batch", "--sources", "09_*.bvh", "--targets", str(data_file("corpus/files/makehuman_mhx_walk1.bvh")),
               "--outputs", "bvh", "-o", str(tmp_path / "out"), "--workers", "1", "--threads", "-q"])
    assert rc == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [r["id"] for r in s["results"]] == ["09_01__makehuman_mhx_walk1"] and s["ok"] == 1
    name = "09_01__makehuman_mhx_walk1/retarget.bvh"
    assert (tmp_path / "out" / name).read_bytes() == (d / "out" / name).read_bytes()
    assert main(["batch", "--sources", "*.nothing", "--targets", "09_01.bvh", "-o", str(tmp_path / "o2")]) == 2


def test_a_running_cluster_through_scheduler(first_run, tmp_path):
    """--scheduler: the same job on a cluster started elsewhere (here, thread
    workers of this process), with no code change."""
    from distributed import LocalCluster
    d, doc, _, _ = first_run
    with LocalCluster(n_workers=1, processes=False, threads_per_worker=1, dashboard_address=":0") as cluster:
        res = run_batch(job_from_dict({**doc, "sources": doc["sources"][:1], "targets": doc["targets"][1:],
                                       "transitions": [], "outputs": ["bvh", "mp4"], "mp4_fps": 10,
                                       "out": str(tmp_path / "out")}, tmp_path),
                        scheduler=cluster.scheduler_address, quiet=True)
    assert res["scheduler"] == cluster.scheduler_address and res["workers"] == 1 and res["ok"] == 1
    name = "09_01__makehuman_mhx_walk1/retarget.bvh"
    assert (tmp_path / "out" / name).read_bytes() == (d / "out" / name).read_bytes()
    # the MP4: the whole clip (149 frames at 120 fps = 1.233 s) at 10 fps
    import imageio_ffmpeg
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "out" / "09_01__makehuman_mhx_walk1" / "clip.mp4"))
    assert frames == 13
