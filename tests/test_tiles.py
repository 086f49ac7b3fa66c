import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from transfer.features import TileCoder, asymmetric_offsets


def test_asymmetric_offsets_follow_odd_displacements():
    off = asymmetric_offsets(4, 3)
    # tiling i, dimension k: i * (2k + 1) / tilings, wrapped to one tile width
    assert np.allclose(off[1], [1 / 4, 3 / 4, 5 / 4 - 1])
    assert np.allclose(off[2], [2 / 4, 6 / 4 - 1, 10 / 4 - 2])
    assert np.allclose(off[0], 0)


@given(x=st.lists(st.floats(-0.5, 1.5, allow_nan=False), min_size=2, max_size=2),
       tilings=st.integers(1, 9), t0=st.integers(1, 7), t1=st.integers(1, 7))
@settings(max_examples=200, deadline=None)
def test_one_tile_per_tiling_in_range(x, tilings, t0, t1):
    tc = TileCoder([0, 0], [1, 1], [t0, t1], tilings)
    idx = tc.encode(np.array(x))
    assert idx.shape == (tilings,)
    assert np.all((idx >= 0) & (idx < tc.n_features))
    # tiling i owns the block [i * n_per_tiling, (i + 1) * n_per_tiling)
    assert np.array_equal(idx // tc.n_per_tiling, np.arange(tilings))


def test_batch_equals_single():
    rng = np.random.default_rng(1)
    tc = TileCoder([-1, 0, 5], [1, 2, 9], [4, 3, 5], 6)
    X = rng.uniform([-1.2, -0.1, 4.5], [1.2, 2.1, 9.5], size=(200, 3))
    batch = tc.encode(X)
    assert batch.shape == (200, 6)
    assert np.array_equal(batch, np.stack([tc.encode(x) for x in X]))


def test_sharing_falls_with_distance():
    tc = TileCoder(0, 1, 5, 8)
    x0 = 0.3
    shared = [len(np.intersect1d(tc.encode(x0), tc.encode(x0 + d))) for d in np.linspace(0, 0.4, 41)]
    assert shared[0] == 8
    assert all(a >= b for a, b in zip(shared, shared[1:]))  # non-increasing
    assert shared[-1] == 0  # two tile widths away: nothing shared


def test_generalisation_matches_tile_geometry():
    # 1-D, 8 tilings of width 0.25: points closer than w/8 share >= 7 tilings; one tile width apart share none
    tc = TileCoder(0, 1, 4, 8)
    assert len(np.intersect1d(tc.encode(0.5), tc.encode(0.5 + 0.25 / 8 * 0.99))) >= 7
    assert len(np.intersect1d(tc.encode(0.5), tc.encode(0.75))) == 0


def test_clipping_to_edge_tiles_is_counted():
    tc = TileCoder([0, 0], [1, 1], 4, 3)
    assert np.array_equal(tc.encode([-5, 0.5]), tc.encode([0, 0.5]))
    assert np.array_equal(tc.encode([1, 7]), tc.encode([1, 1]))
    assert tc.n_clipped == 2
    tc.encode(np.array([[0.5, 0.5], [2, 2], [-1, 0.2]]))
    assert tc.n_clipped == 4 and tc.n_encoded == 7


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="high > low"):
        TileCoder(1, 0, 4, 2)
    with pytest.raises(ValueError, match="tilings"):
        TileCoder(0, 1, 4, 0)
    tc = TileCoder(0, 1, 4, 2)
    with pytest.raises(ValueError, match="NaN"):
        tc.encode(np.array([[0.2], [np.nan]]))
    with pytest.raises(ValueError, match="last dimension 1"):
        tc.encode(np.zeros((3, 2)))


def test_binary_signal_with_one_tile_is_s_and_one_minus_s():
    # the paper's impoverished phi = [1, S, 1 - S]: a 1-tiling, 1-tile coder over [0, 1]
    tc = TileCoder(0, 1, 1, 1)
    assert tc.n_features == 2
    assert tc.encode(0.0).tolist() == [0] and tc.encode(1.0).tolist() == [1]
