"""The compiled per-frame kernel (core/kernels.py) against the numpy paths it
replaces: the same numbers to 1e-12 of the figure's size, on real pairs and
the built-in morph; its fallbacks (no cache folder, a read-only install)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from morphplayer.core import kernels
from morphplayer.core.correspondence import identity_mapping
from morphplayer.core.morph import TransitionPlan
from morphplayer.core.morph.small import KernelOutput
from tests.core.morph import test_rig as T

TOL = 1e-12  # of the larger skeleton's size: both are float64, a few ulps apart



@pytest.fixture(autouse=True)
def _kernel_ready():
    kernels.warm_up(block=True)
    if kernels.kernel() is None:
        pytest.skip(f"the compiled kernel is unavailable: {kernels.status()}")


def _pair(name):
    a, b, mp, loops, at, length, _ = T.PAIRS[name]
    ma, mb = T._clip(a), T._clip(b)
    mapping = T._map(mp) if mp else identity_mapping(ma.skeleton)
    rig = T._rig(ma, mb, mapping, loops)
    rig.realign(TransitionPlan(at[0], at[1], length))
    size = max(ma.skeleton.size(), mb.skeleton.size())
    return rig, size, (ma.duration, mb.duration)


def _close(a, b, tol):
    assert np.abs(a.world - b.world).max() < tol
    assert np.abs(a.length - b.length).max() < tol
    for s in range(2):
        assert a.skin[s].shape == b.skin[s].shape
        assert np.abs(a.skin[s] - b.skin[s]).max() < tol
        assert np.abs(a.sigma[s] - b.sigma[s]).max() < 1e-12


def _times(rng, durs, N):
    """Clip times inside and outside both clips (clamping, looping, cycles) and
    weights including the exact ends, where the kernel reads one side only."""
    ta = rng.uniform(-0.5, 2.5 * durs[0], N)
    tb = rng.uniform(-0.5, 2.5 * durs[1], N)
    w = rng.uniform(0.0, 1.0, N)
    w[: min(N, 2)] = (0.0, 1.0)[: min(N, 2)]
    return ta, tb, w


@pytest.mark.parametrize("name", list(T.PAIRS))
def test_kernel_matches_numpy_paths(name):
    rig, size, durs = _pair(name)
    rng = np.random.default_rng(7)
    ta, tb, w = _times(rng, durs, 12)
    for k in range(12):
        _close(rig.evaluate1(ta[k], tb[k], w[k]), rig.evaluate1_numpy(ta[k], tb[k], w[k]), TOL * size)
    for N in (3, 12):  # the small path's numpy version takes any N; it is the crowd's float64 twin
        _close(rig.evaluate(ta[:N], tb[:N], w[:N]), rig._run_small_numpy(ta[:N], tb[:N], w[:N], True), TOL * size)
    # without skinning: the same world matrices, no skins
    a = rig.evaluate(ta, tb, w, skin=False)
    assert a.skin == [None, None]
    assert np.abs(a.world - rig._run_small_numpy(ta, tb, w, False).world).max() < TOL * size
    # the float32 crowd path, to its own precision
    with kernels.numpy_only():
        crowd = rig.evaluate(ta, tb, w)
    assert crowd.world.dtype == np.float32
    assert np.abs(rig.evaluate(ta, tb, w).world - crowd.world).max() < 2e-5 * size


def test_kernel_follows_realignment_and_reuses_out():
    rig, size, durs = _pair("dog -> human")
    ta, tb, w = _times(np.random.default_rng(2), durs, 20)
    before = rig.evaluate(ta, tb, w)
    rig.set_realign(0.7, (1.0, 0.2, -3.0))  # new sandwich and root rows: the kernel's tables follow
    after = rig.evaluate(ta, tb, w, out=before)
    assert after is before and isinstance(after, KernelOutput)
    _close(after, rig._run_small_numpy(ta, tb, w, True), TOL * size)
    fresh = rig.evaluate(ta, tb, w)
    assert fresh is not before and not np.shares_memory(fresh.world, before.world)
    # a frame keeps its own arrays: a later evaluate1 does not change an earlier one
    one = rig.evaluate1(ta[3], tb[3], w[3])
    keep = one.world.copy()
    rig.evaluate1(ta[4], tb[4], w[4])
    assert np.array_equal(one.world, keep)


def test_session_uses_kernel_and_numpy_only_switches_back():
    from morphplayer.player import load_session
    from morphplayer.resources import assets_dir
    p = assets_dir() / "demo.scene.json"
    if not p.exists():
        pytest.skip("built-in demo scene not generated yet")
    s = load_session(p)
    size = max(s.a.motion.skeleton.size(), s.b.motion.skeleton.size())
    for t in np.linspace(0.0, s.duration, 23):
        f = s.evaluate(t)
        with kernels.numpy_only():
            assert kernels.kernel() is None
            g = s.evaluate(t)
        assert f.w == g.w and f.a_time == g.a_time and f.b_time == g.b_time
        assert np.abs(f.world - g.world).max() < TOL * size
        for c in range(2):
            assert np.abs(f.characters[c].skin - g.characters[c].skin).max() < TOL * size
    assert kernels.kernel() is not None


_PROBE = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import kernels
t = time.perf_counter()
kernels.warm_up(block=True)
print(json.dumps({**kernels.status(), "s": time.perf_counter() - t}))
"""


def _probe(tmp_path, env_extra):
    """Load a copy of kernels.py whose folder cannot take a ``__pycache__`` (a
    file is in its place: a read-only install, even for root)."""
    src = tmp_path / "pkg"
    src.mkdir(exist_ok=True)
    shutil.copy(Path(kernels.__file__), src / "kernels.py")
    (src / "__pycache__").write_text("not a folder")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(env_extra)
    r = subprocess.run([sys.executable, "-c", _PROBE, str(src)], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    import json
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_read_only_install_caches_in_numba_cache_dir(tmp_path):
    cache = tmp_path / "numba-cache"
    st = _probe(tmp_path, {"NUMBA_CACHE_DIR": str(cache)})
    assert st["status"] == "ready" and st["cached"] is True
    assert any(cache.rglob("*.nbi")), "no cache index written"
    again = _probe(tmp_path, {"NUMBA_CACHE_DIR": str(cache)})
    assert again["status"] == "ready" and again["s"] < st["s"]


def test_no_writable_cache_folder_still_compiles(tmp_path):
    blocked = tmp_path / "blocked"
    blocked.write_text("a file, not a folder")
    st = _probe(tmp_path, {"NUMBA_CACHE_DIR": str(blocked / "x"), "HOME": str(blocked),
                           "XDG_CACHE_HOME": str(blocked / "cache")})
    assert st["status"] == "ready" and st["cached"] is False, st


def test_kernels_off_by_environment():
    code = ("import os; os.environ['MORPHPLAYER_KERNELS'] = '0'\n"
            "from morphplayer.core import kernels\n"
            "kernels.warm_up(block=True); assert kernels.kernel() is None, kernels.status()\n"
            "assert kernels.status()['status'] == 'idle'")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parents[3])
    assert r.returncode == 0, r.stderr[-2000:]


def test_bad_times_do_not_read_outside_the_tables():
    """A NaN or huge clip time gives non-finite or clamped numbers, never a read
    outside the tables (numba does not check bounds)."""
    rig, size, durs = _pair("cmu walk -> fox walk")
    for t in (np.nan, np.inf, -np.inf, 1e300, -1e300):
        out = rig.evaluate1(t, 0.5, 0.5)
        assert out.world.shape == (1, rig.M, 4, 4)
        out = rig.evaluate(np.array([t, 0.3]), np.array([0.2, t]), np.array([0.5, 1.0]))
        assert np.isfinite(out.world[:, :, 3, 3]).all()
