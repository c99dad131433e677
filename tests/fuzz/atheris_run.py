"""Coverage-guided fuzzing of the readers with atheris (not run by the suite).

    pip install atheris
    python tests/fuzz/atheris_run.py bvh  -atheris_runs=200000   # or gltf, map, scene
    python tests/fuzz/atheris_run.py gltf -max_total_time=600 tests/fuzz/corpus_gltf/

Arguments after the format go to libFuzzer (``-max_total_time=S``,
``-atheris_runs=N``, a corpus folder to grow).  Each input is written to a
file with the format's suffix and read; an :class:`InputError` is the
promised answer, any other exception is a crash libFuzzer reports with the
input that caused it (``crash-*`` in the working folder).  The seeds are the
generated files of strategies.py's builders, so the search starts inside
the format.
"""
from __future__ import annotations

import os
import sys
import tempfile
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import atheris  # noqa: E402

with atheris.instrument_imports(include=["morphplayer"]):
    from morphplayer.core.correspondence import bind_mapping
    from morphplayer.errors import InputError
    from morphplayer.io.bvh import parse_bvh, read_bvh
    from morphplayer.io.gltf import read_gltf
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.io.scene import read_scene

from tests.fuzz.cases import bvh_text  # noqa: E402

FOLDER = Path(tempfile.mkdtemp(prefix="morphplayer-atheris-"))
(FOLDER / "ok.bvh").write_text(bvh_text())
SKEL = parse_bvh(bvh_text().encode()).skeleton


def _map(p):
    m = read_mapfile(p)
    bind_mapping(m, SKEL, SKEL)


READERS = {"bvh": (".bvh", read_bvh), "gltf": (".glb", lambda p: read_gltf(p)),
           "map": (".json", _map), "scene": (".scene.json", read_scene)}


def seeds(fmt: str) -> list[bytes]:
    if fmt == "bvh":
        return [bvh_text().encode(), bvh_text(offsets=[(0, 0, 0), (0, 1, 0), (1, 0, 0)], star=False).encode()]
    if fmt == "gltf":
        from tests.fuzz.strategies import _rig_doc, glb_bytes
        return [glb_bytes(*_rig_doc())]
    if fmt == "map":
        return [b'{"pairs": [["Hips", "Hips"], ["J1", "J1"]], "twist": {"J1": 10}}']
    return [b'{"version": 1, "a": {"motion": "ok.bvh"}, "transition": {"at": "auto", "length": 0.5}}']


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in READERS:
        sys.exit(f"usage: {sys.argv[0]} {{{','.join(READERS)}}} [libFuzzer options] [corpus folder]")
    fmt = sys.argv.pop(1)
    suffix, reader = READERS[fmt]
    target = FOLDER / f"input{suffix}"
    corpus = [a for a in sys.argv[1:] if not a.startswith("-")]
    for c in corpus:   # seed an empty corpus folder with valid files
        os.makedirs(c, exist_ok=True)
        if not os.listdir(c):
            for i, s in enumerate(seeds(fmt)):
                Path(c, f"seed{i}").write_bytes(s)

    def one(data: bytes) -> None:
        target.write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                reader(target)
            except InputError as e:
                if "\n" in str(e):
                    raise AssertionError(f"error message spans lines: {e!r}")

    atheris.Setup(sys.argv, one)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
