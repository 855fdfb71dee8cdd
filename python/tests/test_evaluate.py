"""evaluate(): the Princeton measure (apps/spectral_eval)."""
import numpy as np
import pytest

import spectral_corr


def test_identity_map_has_zero_error(small_pair):
    _, (W, G) = small_pair
    ev = spectral_corr.evaluate(np.arange(len(W)), W, G)
    assert ev.points == len(W)
    assert ev.mean == 0 and ev.median == 0 and ev.within_005 == 1
    assert ev.errors.shape == (len(W),)
    assert ev.curve.shape == (51, 2) and ev.curve[0, 0] == 0 and ev.curve[-1, 0] == pytest.approx(0.25)
    assert np.all(ev.curve[:, 1] == 1)


def test_errors_grow_with_a_shifted_map_and_flips_are_reported(small_pair):
    _, (W, G) = small_pair
    n = len(W)
    shifted = np.roll(np.arange(n), 7)
    ev = spectral_corr.evaluate(shifted, (W, G), threads=1)
    assert ev.mean > 0.01 and not ev.flipped
    # when the "mirror" of every vertex is what the map predicts, the mirrored ground truth wins
    sym = np.empty(n, dtype=np.int64)
    sym[np.arange(n)] = shifted
    ev2 = spectral_corr.evaluate(shifted, (W, G), sym=sym)
    assert ev2.flipped and ev2.symmetry_used and ev2.mean == 0 and ev2.mean_direct == pytest.approx(ev.mean)


def test_ground_truth_pairs_and_unmatched_vertices(small_pair):
    _, (W, G) = small_pair
    m = np.arange(len(W))
    m[3] = -1
    pairs = np.array([[3, 3], [4, 4], [5, 5]])
    ev = spectral_corr.evaluate(m, W, G, ground_truth=pairs)
    assert ev.points == 3
    assert list(ev.errors) == [1.0, 0.0, 0.0]  # unmatched counts as 1
    ev2 = spectral_corr.evaluate(m, W, G, ground_truth=(pairs[:, 0], pairs[:, 1]), ground_truth_sym=[3, 4, 5])
    assert ev2.symmetry_used and list(ev2.errors) == [1.0, 0.0, 0.0]


def test_bad_evaluate_input(small_pair):
    _, (W, G) = small_pair
    with pytest.raises(ValueError, match="ground-truth source vertex 5000 out of range"):
        spectral_corr.evaluate(np.arange(len(W)), W, G, ground_truth=[[5000], [0]])
    with pytest.raises(ValueError, match="identity ground truth needs"):
        spectral_corr.evaluate(np.arange(len(W) + 1), W, G)
    with pytest.raises(ValueError, match="sym has 3 entries"):
        spectral_corr.evaluate(np.arange(len(W)), W, G, sym=[0, 1, 2])
    with pytest.raises(ValueError, match="unknown name 'fast'"):
        spectral_corr.evaluate(np.arange(len(W)), W, G, geodesics="fast")
    with pytest.raises(ValueError, match=r"target mesh: vertex 0 has non-finite coordinate"):
        W2 = W.copy()
        W2[0, 0] = np.nan
        spectral_corr.evaluate(np.arange(len(W)), W2, G)
