"""The robustness corpus of issue 15, regenerated and run: RELIABILITY.md's figures.

    python benchmarks/reliability.py [--cases N] [--seed S] [--soak N] [--json OUT.json] [--against CHECKOUT]

Builds a corpus of malformed and unusual inputs in a scratch folder: the
classes of issue 15 (tests/fuzz/test_regressions.py builds the same) plus N
random damages (truncations, inserted and flipped bytes, JSON members
replaced) of valid BVH, glTF, map and scene files; runs ``info``,
``map suggest``, ``retarget``, ``transition`` and ``render`` on each the
file fits, in this process through ``morphplayer.cli.main`` (a run past 30 s
is a hang), and counts how many kept the promise: exit 0, or exit 2 with one
line and nothing under the output's name.  Then a soak: the same reads and
retargets repeated, resident memory sampled.
"""
from __future__ import annotations

import argparse
import base64
import json
import os
import random
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import numpy as np  # noqa: E402

import tests.io  # noqa: E402,F401  (this checkout's tests package, before a baseline's path)
from tests.fuzz.cases import Hang, bvh_text, identity_map, run_cli  # noqa: E402

# --against CHECKOUT: run the same corpus on another checkout's package (a
# baseline); its morphplayer must come first, before anything imports one.
if "--against" in sys.argv:
    sys.path.insert(0, str(Path(sys.argv[sys.argv.index("--against") + 1]).resolve()))


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def rig_json():
    from tests.fuzz.strategies import _rig_doc
    return _rig_doc()


def glb(js, blob):
    from tests.fuzz.strategies import glb_bytes
    return glb_bytes(js, blob)


def damage(data: bytes, rng: random.Random) -> bytes:
    for _ in range(rng.randint(1, 3)):
        if not data:
            break
        i = rng.randrange(len(data))
        op = rng.choice(["cut", "insert", "flip", "dup"])
        if op == "cut":
            data = data[:i]
        elif op == "insert":
            data = data[:i] + bytes(rng.randrange(256) for _ in range(rng.randint(1, 8))) + data[i:]
        elif op == "flip":
            data = data[:i] + bytes([data[i] ^ (1 << rng.randrange(8))]) + data[i + 1:]
        else:
            j = min(len(data), i + rng.randint(1, 64))
            data = data[:j] + data[i:j] * rng.randint(1, 4) + data[j:]
    return data


def mutate_json(doc, rng: random.Random):
    doc = json.loads(json.dumps(doc))
    leaves = [None, True, 0, -1, 1e308, -1e308, 2 ** 63, "", "x" * 1000, [], {}, "../x", "a\u0000b", [0] * 3]
    for _ in range(rng.randint(1, 3)):
        node = doc
        for _ in range(rng.randint(0, 5)):
            kids = list(node.items()) if isinstance(node, dict) else list(enumerate(node)) if isinstance(node, list) else []
            kids = [(k, v) for k, v in kids if isinstance(v, (dict, list)) and v]
            if not kids:
                break
            node = rng.choice(kids)[1]
        if isinstance(node, dict) and node:
            k = rng.choice(sorted(node))
            if rng.random() < 0.3:
                del node[k]
            else:
                node[k] = rng.choice(leaves)
        elif isinstance(node, list) and node:
            node[rng.randrange(len(node))] = rng.choice(leaves)
    return doc


def build_corpus(folder: Path, n: int, seed: int, devices: bool = True) -> list:
    """``[(label, path, kind)]``, kind in bvh/gltf/map/scene."""
    rng = random.Random(seed)
    ok_bvh = folder / "ok.bvh"
    ok_bvh.write_text(bvh_text(frames=np.random.default_rng(seed).uniform(-20, 20, (20, 9))))
    (folder / "id.json").write_text(identity_map(["Hips", "J1"]))
    js, blob = rig_json()
    (folder / "ok.glb").write_bytes(glb(js, blob))
    out = []

    def add(label, name, data, kind):
        p = folder / name
        if isinstance(data, str):
            data = data.encode()
        p.write_bytes(data)
        out.append((label, p, kind))

    # --- the classes of issue 15
    add("offset 1e308", "c_off.bvh", bvh_text(offsets=[(0, 0, 0), (0, 1e308, 0)]), "bvh")
    add("bom", "c_bom.bvh", b"\xef\xbb\xbf" + ok_bvh.read_bytes(), "bvh")
    add("crlf", "c_crlf.bvh", ok_bvh.read_bytes().replace(b"\n", b"\r\n"), "bvh")
    wide = [(0, 0, 0)] + np.random.default_rng(1).normal(size=(100, 3)).tolist()
    add("100 joints under one root", "c_wide.bvh", bvh_text(offsets=wide), "bvh")
    add("50k-character name", "c_name.bvh", bvh_text(names=["Hips", "x" * 50_000]), "bvh")
    add("deep map", "c_deep.json", '{"pairs": ' + "[" * 200_000 + "]" * 200_000 + "}", "map")
    add("30k unknown pairs", "c_30k.json", json.dumps({"pairs": [[f"x{i}", f"y{i}"] for i in range(30_000)]}), "map")
    add("deep scene", "c_deep.scene.json", '{"a": ' + "[" * 200_000 + "]" * 200_000 + "}", "scene")
    add("deep glTF", "c_deep.gltf", '{"asset": {"version": "2.0"}, "x": ' + "[" * 200_000 + "]" * 200_000 + "}", "gltf")
    j2 = json.loads(json.dumps(js))
    j2["extensionsRequired"] = "KHR_x"
    add("extensionsRequired string", "c_ext.glb", glb(j2, blob), "gltf")
    j2 = json.loads(json.dumps(js))
    j2["bufferViews"][0]["byteStride"] = 4
    add("byteStride < element", "c_stride.glb", glb(j2, blob), "gltf")
    j2 = json.loads(json.dumps(js))
    j2["nodes"][0] = {"name": "Armature", "children": [1, 3], "matrix": [0.0] * 16}
    add("zero node matrix", "c_zero.glb", glb(j2, blob), "gltf")
    j2 = json.loads(json.dumps(js))
    j2["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    add("data: URI holding the BIN", "c_data.gltf", json.dumps(j2), "gltf")
    j2 = json.loads(json.dumps(js))
    j2["nodes"] += [{}] * 900_000
    add("900,000 empty nodes", "c_nodes.gltf", json.dumps(j2).replace('"uri"', '"_uri"'), "gltf")
    j2 = json.loads(json.dumps(js))
    j2["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    add("symlink-loop buffer", "c_loop.gltf", json.dumps(dict(j2, buffers=[{"byteLength": len(blob), "uri": "l1.bin"}])),
        "gltf")
    (folder / "l1.bin").symlink_to("l2.bin")
    (folder / "l2.bin").symlink_to("l1.bin")
    (folder / "c_loop.bvh").symlink_to("c_loop2.bvh")
    (folder / "c_loop2.bvh").symlink_to("c_loop.bvh")
    out.append(("symlink loop", folder / "c_loop.bvh", "bvh"))
    if devices:   # an old reader reads /dev/zero until memory runs out: not for baselines
        (folder / "c_zero.bvh").symlink_to("/dev/zero")
        out.append(("link to /dev/zero", folder / "c_zero.bvh", "bvh"))
    for name, kind in (("c_fifo.bvh", "bvh"), ("c_fifo.json", "map"), ("c_fifo.glb", "gltf"),
                       ("c_fifo.scene.json", "scene")):
        os.mkfifo(folder / name)
        out.append(("FIFO", folder / name, kind))
    add("NUL in scene path", "c_nul.scene.json", json.dumps({"version": 1, "a": {"motion": "ok\u0000.bvh"}}), "scene")
    # --- random damage of valid files
    scene = json.dumps({"version": 1, "a": {"motion": "ok.bvh"}, "b": {"motion": "ok.glb"}, "map": "id.json",
                        "transition": {"at": "auto", "length": 0.3}})
    bases = {"bvh": ok_bvh.read_bytes(), "gltf": glb(js, blob), "map": (folder / "id.json").read_bytes(),
             "scene": scene.encode()}
    suffix = {"bvh": ".bvh", "gltf": ".glb", "map": ".json", "scene": ".scene.json"}
    for i in range(n):
        kind = ["bvh", "gltf", "map", "scene"][i % 4]
        if kind == "gltf" and rng.random() < 0.7:
            data = glb(mutate_json(js, rng), blob)
        elif kind in ("map", "scene") and rng.random() < 0.6:
            data = json.dumps(mutate_json(json.loads(bases[kind]), rng)).encode()
        else:
            data = damage(bases[kind], rng)
        add(f"random {kind}", f"r{i:04d}{suffix[kind]}", data, kind)
    return out


def commands(path: Path, kind: str, folder: Path, k: int) -> list:
    ok, mp = folder / "ok.bvh", folder / "id.json"
    o = folder / "out"
    if kind == "bvh":
        return [["info", path], ["map", "suggest", path, ok, "-o", o / f"m{k}.json"],
                ["retarget", ok, "--onto", path, "--map", mp, "-o", o / f"r{k}.bvh"],
                ["transition", path, ok, "--map", mp, "--length", "0.2", "-o", o / f"t{k}.bvh"],
                ["render", path, "--frames", "1", "--size", "32x18", "-q", "-o", o / f"v{k}.mp4"]]
    if kind == "gltf":
        return [["info", path], ["map", "suggest", path, path, "-o", o / f"m{k}.json"],
                ["retarget", folder / "ok.glb", "--onto", path, "--map", mp, "-o", o / f"r{k}.glb"],
                ["render", path, "--frames", "1", "--size", "32x18", "-q", "-o", o / f"v{k}.mp4"]]
    if kind == "map":
        return [["retarget", ok, "--onto", ok, "--map", path, "-o", o / f"r{k}.bvh"],
                ["transition", ok, ok, "--map", path, "--length", "0.2", "-o", o / f"t{k}.bvh"]]
    return [["render", path, "--frames", "1", "--size", "32x18", "-q", "-o", o / f"v{k}.mp4"]]


def run_corpus(corpus, folder: Path, seconds: float) -> dict:
    tally, broken = Counter(), []
    for k, (label, path, kind) in enumerate(corpus):
        for argv in commands(path, kind, folder, k):
            tally["runs"] += 1
            t = time.perf_counter()
            try:
                rc, lines = run_cli(argv, seconds)
            except Hang:
                tally["hangs"] += 1
                broken.append((label, str(argv[0]), "hang"))
                continue
            except BaseException as e:   # noqa: BLE001 - counting tracebacks is the point
                tally["tracebacks"] += 1
                broken.insert(0, (label, str(argv[0]), f"{type(e).__name__}: {e}"[:160]))
                traceback.print_exc(limit=3, file=sys.stderr)
                continue
            tally["seconds"] += time.perf_counter() - t
            errs = [ln for ln in lines if not ln.startswith("morphplayer: note")]
            out = Path(argv[argv.index("-o") + 1]) if "-o" in argv else None
            if rc == 0:
                tally["ok"] += 1
            elif rc == 2 and len(errs) == 1 and errs[0].startswith("morphplayer: ") and not (out and out.exists()):
                tally["one-line"] += 1
            else:
                tally["broken"] += 1
                broken.append((label, str(argv[0]), f"rc {rc}: {lines[:2]}"))
    tally["cases"] = len(corpus)
    return {"tally": dict(tally), "broken": broken}


def soak(folder: Path, rounds: int) -> dict:
    from morphplayer.io.gltf import read_gltf
    fox = ROOT.parent / "shared" / "data" / "gltf" / "Fox.glb"
    fox = Path(os.environ.get("MORPHPLAYER_TEST_DATA", fox.parent.parent)) / "gltf" / "Fox.glb"
    samples = []
    mp = folder / "fox.json"
    if fox.exists():
        mp.write_text(identity_map(read_gltf(fox).skeleton.names))
    argvs = [["info", folder / "ok.glb"], ["info", folder / "c_off.bvh"]]
    if fox.exists():
        argvs.insert(0, ["retarget", fox, "--onto", fox, "--map", mp, "-o", folder / "soak.glb", "--quiet"])
    for i in range(rounds):
        for argv in argvs:
            try:
                run_cli(argv)
            except Exception:   # a baseline's traceback: counted above, not the soak's concern
                pass
        if i % max(1, rounds // 10) == 0 or i == rounds - 1:
            samples.append(round(rss_mb(), 1))
    return {"rounds": rounds, "rss_mb": samples}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=400, help="random damaged files (default 400)")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--soak", type=int, default=200, help="soak rounds (default 200)")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds before a run counts as a hang")
    ap.add_argument("--json", default=None)
    ap.add_argument("--against", default=None, metavar="CHECKOUT",
                    help="run on another checkout's morphplayer (a baseline; the /dev/zero case is left out)")
    a = ap.parse_args(argv)
    import warnings
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory(prefix="morphplayer-reliability-") as d:
        folder = Path(d)
        (folder / "out").mkdir()
        t = time.perf_counter()
        corpus = build_corpus(folder, a.cases, a.seed, devices=a.against is None)
        res = run_corpus(corpus, folder, a.timeout)
        res["corpus_seconds"] = round(time.perf_counter() - t, 1)
        res["soak"] = soak(folder, a.soak)
    t = res["tally"]
    print(f"{t['cases']} cases, {t['runs']} runs: {t.get('ok', 0)} exit 0, {t.get('one-line', 0)} one-line errors, "
          f"{t.get('broken', 0)} broken promises, {t.get('hangs', 0)} hangs, {t.get('tracebacks', 0)} tracebacks "
          f"({res['corpus_seconds']} s)")
    import morphplayer
    print(f"package: {Path(morphplayer.__file__).parent}")
    for b in res["broken"][:20]:
        print("  ", b)
    print(f"soak: {res['soak']['rounds']} rounds, resident MB {res['soak']['rss_mb']}")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0 if not res["broken"] else 1


if __name__ == "__main__":
    sys.exit(main())
