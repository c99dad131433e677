"""The morph's weight curves and timing (:mod:`morphplayer.core.morph.plan`)."""
import numpy as np
import pytest

from morphplayer.core.morph.plan import CURVES, EASING_CURVES, TransitionPlan, weight, weight_slope


@pytest.mark.parametrize("curve", CURVES)
def test_weight_curves(curve):
    u = np.linspace(-0.5, 1.5, 2001)
    w = weight(u, curve)
    assert np.all(w[u <= 0] == 0.0) and np.all(w[u >= 1] == 1.0)
    assert np.all(np.diff(w) >= 0.0)
    assert weight(0.5, curve) == pytest.approx(0.5)
    # the slope is the derivative
    h = 1e-6
    uu = np.linspace(0.01, 0.99, 50)
    assert np.allclose((weight(uu + h, curve) - weight(uu - h, curve)) / (2 * h), weight_slope(uu, curve), atol=1e-6)
    if curve in EASING_CURVES:
        assert weight_slope(0.0, curve) == 0.0 and weight_slope(1.0, curve) == pytest.approx(0.0, abs=1e-12)
        assert weight(1e-3, curve) < 1e-5  # eases in: second order at the ends
    else:
        assert weight_slope(0.0, curve) == 1.0
    with pytest.raises(ValueError):
        weight(0.5, "bounce")


def test_plan_without_warp():
    p = TransitionPlan(2.0, 5.0, 1.0, "cosine")
    ta, tb, w = p.times(np.array([0.0, 2.0, 2.5, 3.0, 4.0]))
    assert np.allclose(ta, [0, 2, 2.5, 3, 4]) and np.allclose(tb, [3, 5, 5.5, 6, 7])
    assert np.allclose(w, [0, 0, 0.5, 1, 1])
    assert p.times(2.5) == (2.5, 5.5, pytest.approx(0.5))
    assert (p.start, p.end, p.a_end, p.b_end) == (2.0, 3.0, 3.0, 6.0)
    with pytest.raises(ValueError):
        TransitionPlan(0.0, 0.0, 0.0)


def test_plan_time_warp_locks_the_cycles():
    pa, pb = 1.2, 0.6
    p = TransitionPlan(1.0, 3.0, 2.0, "smoothstep", (pa, pb))
    t = np.linspace(p.start, p.end, 401)
    ta, tb, w = p.times(t)
    # same fraction of a cycle advanced on both sides, all through the window
    assert np.allclose((ta - 1.0) / pa, (tb - 3.0) / pb, atol=1e-9)
    ra, rb = np.gradient(ta, t), np.gradient(tb, t)
    assert ra[0] == pytest.approx(1.0, abs=1e-3) and rb[0] == pytest.approx(pb / pa, abs=1e-3)
    assert ra[-1] == pytest.approx(pa / pb, abs=1e-3) and rb[-1] == pytest.approx(1.0, abs=1e-3)
    # rate 1 outside, continuous at the ends
    ta2, tb2, _ = p.times(np.array([0.5, p.end + 0.5]))
    assert ta2[0] == 0.5 and tb2[1] == pytest.approx(p.b_end + 0.5)
    assert p.times(p.end)[1] == pytest.approx(p.b_end)

