"""A suggested map must not depend on the interpreter's hash seed.

Equal-priority label groups were once matched in set order, so the frog onto
the spider (corpus) came out in four different maps over six seeds, one with a
leg pair missing its mirror. Each seed runs in its own interpreter, since the
seed is fixed at start-up."""
import json
import os
import subprocess
import sys

import pytest

from tests.conftest import data_file

SEEDS = ("0", "1", "2", "3")


def _suggest(src, tgt, out, seed):
    env = dict(os.environ, PYTHONHASHSEED=seed)
    r = subprocess.run([sys.executable, "-m", "morphplayer", "map", "suggest", str(src), str(tgt), "-o", str(out)],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())["pairs"]


@pytest.mark.parametrize("src,tgt", [("quaternius_frog", "quaternius_spider")])
def test_suggestion_is_the_same_for_every_hash_seed(src, tgt, tmp_path):
    a = data_file(f"corpus/files/{src}.glb")
    b = data_file(f"corpus/files/{tgt}.glb")
    maps = [_suggest(a, b, tmp_path / f"m{s}.json", s) for s in SEEDS]
    assert maps[0], "no pairs suggested"
    for s, m in zip(SEEDS[1:], maps[1:]):
        assert m == maps[0], f"PYTHONHASHSEED={s} gave another map"
