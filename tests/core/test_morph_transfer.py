"""Matching a source clip's morph weights to a target's targets
(:func:`morphplayer.core.morph_transfer.carry_weights`): by name, by index,
or not at all with a warning; generated names never match."""
import numpy as np

from morphplayer.core.morph_targets import MorphTargets
from morphplayer.core.morph_transfer import carry_weights


def _targets(names, default=None):
    T = len(names)
    return MorphTargets(np.zeros((T, 4, 3), np.float32), None,
                        np.full(T, 0.25) if default is None else np.asarray(default, np.float64), tuple(names))


W = np.arange(12, dtype=np.float64).reshape(4, 3) / 12.0   # 4 frames x 3 source targets


def test_by_name_in_the_targets_order():
    got = carry_weights(("a", "b", "c"), W, _targets(["c", "a", "x"]))
    np.testing.assert_array_equal(got.weights[:, 0], W[:, 2])
    np.testing.assert_array_equal(got.weights[:, 1], W[:, 0])
    np.testing.assert_array_equal(got.weights[:, 2], 0.25)        # the target's default
    assert "'x'" in got.warning and "'b'" in got.warning and "by name (2 of 3" in got.note


def test_by_index_when_counts_agree():
    got = carry_weights(("0:0", "0:1", "0:2"), W, _targets(["1:0", "1:1", "1:2"]))
    np.testing.assert_array_equal(got.weights, W)
    assert got.warning is None and "by index" in got.note           # generated names: nothing to disagree
    got = carry_weights(("a", "b", "c"), W, _targets(["x", "y", "z"]))
    np.testing.assert_array_equal(got.weights, W)
    assert "by index" in got.warning                                # both named, differently


def test_generated_names_never_match_by_name():
    got = carry_weights(("3:0", "3:1", "3:2"), W, _targets(["3:1", "z"]))
    assert got.weights is None and "not carried" in got.warning


def test_nothing_to_carry_or_nowhere_to_carry():
    assert carry_weights(("a",), None, _targets(["a"])).warning is None
    got = carry_weights(("a", "b", "c"), W, None)
    assert got.weights is None and "has none" in got.warning and "\n" not in got.warning
