import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gvf.features import TileCoder, asymmetric_offsets


def brute_force_tiles(x, low, high, tiles, tilings: int) -> list[int]:
    """The active feature of every tiling, from the formula of tiles.py's docstring, in exact arithmetic (an
    independent reference: plain Python, no numpy, nothing from transfer.features).

    Dimension k has ``tiles[k]`` tiles of width ``w_k = (high_k - low_k) / tiles[k]`` over the box; tiling i is displaced
    by ``i * (2k + 1) / tilings`` of a tile width, wrapped to one width (``(i * (2k + 1) mod tilings) / tilings``),
    toward lower values: its cell along k holds ``x_k`` when ``floor((x_k - low_k) / w_k + offset) = cell``.  A displaced
    grid needs ``tiles[k] + 1`` cells along k to cover the box.  Inputs are clipped to the box first, and the cell
    ``tiles[k]`` is the last one (reached by ``x_k = high_k`` when the offset is 0).  Index: tiling i owns the block
    ``[i * P, (i + 1) * P)``, ``P = prod(tiles[k] + 1)``, and the cell (c_0, ..., c_{d-1}) sits at its row-major
    position ``c_0 * (tiles[1] + 1) * ... + ... + c_{d-1}``.
    """
    d = len(low)
    cells = [t + 1 for t in tiles]
    per_tiling = math.prod(cells)
    out = []
    for i in range(tilings):
        coord = []
        for k in range(d):
            xk = min(max(Fraction(x[k]), Fraction(low[k])), Fraction(high[k]))  # clip to the box
            width = (Fraction(high[k]) - Fraction(low[k])) / tiles[k]
            offset = Fraction(i * (2 * k + 1) % tilings, tilings)
            c = math.floor((xk - Fraction(low[k])) / width + offset)
            coord.append(min(c, tiles[k]))
        flat = 0
        for k in range(d):
            flat = flat * cells[k] + coord[k]
        out.append(i * per_tiling + flat)
    return out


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
    reference = np.array([brute_force_tiles(x.tolist(), [-1, 0, 5], [1, 2, 9], [4, 3, 5], 6) for x in X])
    assert np.array_equal(batch, reference)
    assert np.array_equal(np.stack([tc.encode(x) for x in X]), reference)


def test_brute_force_reference_by_hand():
    # 1-D, 4 tiles of width 0.25 over [0, 1], 2 tilings: tiling 1 is displaced by half a width (5 cells each)
    assert brute_force_tiles([0.3], [0], [1], [4], 2) == [1, 5 + 1]     # 0.3 / 0.25 = 1.2; 1.2 + 0.5 = 1.7
    assert brute_force_tiles([0.4], [0], [1], [4], 2) == [1, 5 + 2]     # 1.6 + 0.5 = 2.1
    assert brute_force_tiles([1.0], [0], [1], [4], 2) == [4, 5 + 4]     # the last cell: 4, and floor(4.5) = 4
    assert brute_force_tiles([-3.0], [0], [1], [4], 2) == [0, 5 + 0]    # clipped to 0
    # 2-D, 2 x 3 tiles (cells 3 x 4 = 12 per tiling), 3 tilings: offsets (i/3, 3i/3 mod 1) = (i/3, 0)
    assert brute_force_tiles([0.7, 0.5], [0, 0], [1, 1], [2, 3], 3) == [
        1 * 4 + 1, 12 + 1 * 4 + 1, 24 + 2 * 4 + 1]                       # u = (1.4, 1.5); 1.4 + 2/3 = 2.07 -> 2


@given(x=st.lists(st.floats(-0.5, 1.5, allow_nan=False), min_size=2, max_size=2),
       tilings=st.integers(1, 9), t0=st.integers(1, 7), t1=st.integers(1, 7))
@settings(max_examples=200, deadline=None)
def test_single_encoding_equals_the_formula(x, tilings, t0, t1):
    # an input within round-off of a cell boundary (x = 1/3 with 3 tiles) may fall on either side of it in floating
    # point; exact boundaries are checked on their own below
    assume(all(abs(u - round(u)) > 1e-9 for i in range(tilings) for k, t in enumerate((t0, t1)) if 0 < x[k] < 1
               for u in [x[k] * t + (i * (2 * k + 1) % tilings) / tilings]))
    tc = TileCoder([0, 0], [1, 1], [t0, t1], tilings)
    assert tc.encode(np.array(x)).tolist() == brute_force_tiles(x, [0, 0], [1, 1], [t0, t1], tilings)


def test_batch_encoding_equals_the_formula_on_edges_and_tile_boundaries():
    # 4 tilings of 4 tiles: offsets are multiples of a quarter width, so these inputs sit exactly on cell
    # boundaries of some tiling (floor puts a boundary in the upper cell), on the box's edges and outside it
    tc = TileCoder([0, -2], [1, 2], [4, 4], 4)
    values = [-0.1, 0.0, 1 / 16, 0.125, 0.1875, 0.25, 0.5, 0.75, 15 / 16, 1.0, 1.3]
    X = np.array([[a, 4 * b - 2] for a, b in itertools.product(values, values)])
    reference = np.array([brute_force_tiles(x.tolist(), [0, -2], [1, 2], [4, 4], 4) for x in X])
    assert np.array_equal(tc.encode(X), reference)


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
