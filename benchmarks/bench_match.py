"""Motion matching cost: what the player pays when the window length changes.

    .venv/bin/python benchmarks/bench_match.py

CMU 01_01 (2752 frames, 23 s) against 02_01 (344 frames), identity map,
both clamped, analysis at the rate that keeps every span under
``MAX_FRAMES``: ``find_matches`` for window lengths 0.5, 1.0 and 1.5 s, and
its window-cost step alone, the current diagonal prefix walk beside the
previous skew-and-cumsum version (kept here as the baseline) on the same
distance matrix in the same run.
"""
from __future__ import annotations

import sys

import numpy as np

from common import DATA, machine, timeit

from morphplayer.core.correspondence import identity_mapping
from morphplayer.core.meta_skeleton import bind_for_morph, build_meta_skeleton, morph_alignment
from morphplayer.core.motion_match import analysis_rate, distance_matrix, find_matches, pose_features, window_costs
from morphplayer.core.retarget import hip_height
from morphplayer.io.bvh import read_bvh


def skew_window_costs(D: np.ndarray, K: int, n_a: int, n_b: int) -> np.ndarray:
    """The previous implementation: skew D so diagonals become columns, cumsum."""
    Fa, Fb = D.shape
    i = np.arange(Fa)[:, None]
    c = np.arange(Fa + Fb - 1)[None, :]
    j = c - (Fa - 1) + i
    valid = (j >= 0) & (j < Fb)
    sk = np.where(valid, D[i, np.clip(j, 0, Fb - 1)], 0.0)
    cs = np.concatenate([np.zeros((1, sk.shape[1])), np.cumsum(sk, axis=0)])
    ii = np.arange(n_a)[:, None]
    cc = np.arange(n_b)[None, :] - ii + (Fa - 1)
    return (cs[ii + K, cc] - cs[ii, cc]) / K


def main():
    pa, pb = DATA / "bvh" / "01_01.bvh", DATA / "bvh" / "02_01.bvh"
    if not pa.exists():
        sys.exit(f"bench_match: {pa} not found (set MORPHPLAYER_TEST_DATA)")
    a, b = read_bvh(pa), read_bvh(pb)
    bound, side = bind_for_morph(identity_mapping(a.skeleton), a.skeleton, b.skeleton)
    meta = build_meta_skeleton(morph_alignment(bound), side)
    print(f"machine: {machine()}")
    print(f"A: 01_01.bvh ({a.num_frames} frames), B: 02_01.bvh ({b.num_frames} frames)")
    print(f"{'window s':>9}{'find_matches ms':>17}{'costs ms':>10}{'previous ms':>13}{'x':>7}  D shape")
    for L in (0.5, 1.0, 1.5):
        fm = timeit(lambda: find_matches(meta, a, b, L), repeat=7, warmup=1)["median_ms"]
        rate = analysis_rate(a, (a.duration, b.duration))
        K = int(round(L * rate)) + 1
        n_a = int(np.floor(a.duration * rate + 1e-9)) + 1 - K + 1
        n_b = int(np.floor(b.duration * rate + 1e-9)) + 1 - K + 1
        fa = pose_features(meta, 0, a, np.arange(n_a + K - 1) / rate, False, None, hip_height(a))
        fb = pose_features(meta, 1, b, np.arange(n_b + K - 1) / rate, False, None, hip_height(b))
        D = distance_matrix(fa, fb)
        assert np.allclose(window_costs(D, K, n_a, n_b), skew_window_costs(D, K, n_a, n_b), rtol=1e-12, atol=1e-12)
        new = timeit(lambda: window_costs(D, K, n_a, n_b), repeat=9)["median_ms"]
        old = timeit(lambda: skew_window_costs(D, K, n_a, n_b), repeat=9)["median_ms"]
        print(f"{L:>9.1f}{fm:>17.1f}{new:>10.2f}{old:>13.1f}{old / new:>7.0f}  {D.shape}")
    print("x = previous / current window-cost time, same matrix, same run")


if __name__ == "__main__":
    main()
