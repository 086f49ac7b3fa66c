"""Tile coding: scalar signals to sparse binary features (Sutton & Barto 2018, Sec. 9.5.4).

A ``TileCoder`` lays ``tilings`` grids over the box ``[low, high]``; each grid has ``tiles[k]`` tiles along dimension
``k`` and is displaced from the first by ``i * (1, 3, 5, ...) / tilings`` of a tile width (tiling ``i``), the
asymmetric offsets Sutton & Barto recommend over uniform ones, which align the tilings along the diagonal.  Because a
displaced grid must still cover the box, each grid has ``tiles[k] + 1`` cells along dimension ``k``.

Exactly one cell per tiling is active, so ``encode`` returns ``tilings`` integer indices in ``[0, n_features)``.

Inputs outside ``[low, high]`` are clipped to the box before coding, so they activate the edge tiles.  Every call
counts the clipped inputs (rows with any component outside the box) in ``n_clipped`` (of ``n_encoded``), so a run
can report how often it happened.  NaN inputs raise ``ValueError``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["TileCoder", "tile_indices", "asymmetric_offsets"]


def asymmetric_offsets(tilings: int, dims: int) -> np.ndarray:
    """Offsets of each tiling, in tile widths: ``offsets[i, k] = (i * (2k + 1) / tilings) mod 1``, shape (tilings, dims)."""
    i = np.arange(tilings)[:, None]
    k = np.arange(dims)[None, :]
    return np.mod(i * (2 * k + 1) / tilings, 1.0)


def tile_indices(u: np.ndarray, tiles: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Active cell of every tiling for scaled inputs.

    Args:
      u: (..., d) inputs already scaled to tile units and clipped, i.e. ``0 <= u[..., k] <= tiles[k]``.
      tiles: (..., d) or (d,) tile counts per dimension (broadcast against ``u``).
      offsets: (tilings, d) offsets in tile widths, in [0, 1).

    Returns:
      (..., tilings) int64 indices into ``tilings * prod(tiles + 1)`` features; tiling ``i`` owns the block
      ``[i * prod(tiles + 1), (i + 1) * prod(tiles + 1))``.
    """
    tiles = np.asarray(tiles, dtype=np.int64)
    cells = tiles + 1  # (..., d)
    # (..., tilings, d) cell coordinate of each tiling; floor(u + o) lies in [0, tiles] since u <= tiles and o < 1.
    coord = np.floor(u[..., None, :] + offsets).astype(np.int64)
    np.minimum(coord, tiles[..., None, :], out=coord)
    d = u.shape[-1]
    flat = coord[..., 0]
    for k in range(1, d):  # row-major ravel of the cell coordinate
        flat = flat * cells[..., None, k] + coord[..., k]
    per_tiling = np.prod(cells, axis=-1)[..., None]  # (..., 1)
    return flat + np.arange(offsets.shape[0]) * per_tiling


class TileCoder:
    """Tile coder over the box ``[low, high]`` with ``tiles`` tiles per dimension and ``tilings`` tilings.

    Args:
      low, high: (d,) bounds (scalars for d = 1).
      tiles: (d,) positive tile counts per dimension (scalar broadcast).
      tilings: number of tilings (>= 1).
    """

    def __init__(self, low, high, tiles, tilings: int):
        self.low = np.atleast_1d(np.asarray(low, dtype=np.float64))
        self.high = np.atleast_1d(np.asarray(high, dtype=np.float64))
        d = self.low.shape[0]
        self.tiles = np.broadcast_to(np.atleast_1d(np.asarray(tiles, dtype=np.int64)), (d,)).copy()
        if self.low.shape != (d,) or self.high.shape != (d,):
            raise ValueError(f"TileCoder: low and high must have the same shape (d,), got {self.low.shape} and {self.high.shape}")
        if not np.all(self.high > self.low):
            raise ValueError(f"TileCoder: need high > low in every dimension, got low={self.low}, high={self.high}")
        if np.any(self.tiles < 1):
            raise ValueError(f"TileCoder: tiles must be >= 1, got {self.tiles}")
        if int(tilings) < 1:
            raise ValueError(f"TileCoder: tilings must be >= 1, got {tilings}")
        self.tilings = int(tilings)
        self.dims = d
        self.offsets = asymmetric_offsets(self.tilings, d)
        self._scale = self.tiles / (self.high - self.low)
        self.n_per_tiling = int(np.prod(self.tiles + 1))
        self.n_features = self.tilings * self.n_per_tiling
        self.n_clipped = 0
        self.n_encoded = 0

    def scale(self, X: np.ndarray) -> np.ndarray:
        """Map inputs (..., d) to tile units, clipping to the box and counting clipped rows."""
        X = np.asarray(X, dtype=np.float64)
        if X.shape[-1] != self.dims:
            raise ValueError(f"TileCoder: expected inputs with last dimension {self.dims}, got shape {X.shape}")
        if np.isnan(X).any():
            bad = np.argwhere(np.isnan(X))[0]
            raise ValueError(f"TileCoder: NaN input at index {tuple(int(b) for b in bad)}")
        outside = (X < self.low) | (X > self.high)
        rows = outside.any(axis=-1)
        self.n_clipped += int(np.count_nonzero(rows))
        self.n_encoded += int(rows.size)
        u = (np.clip(X, self.low, self.high) - self.low) * self._scale
        return u

    def encode(self, X) -> np.ndarray:
        """Active feature indices: (d,) -> (tilings,), (T, d) -> (T, tilings), int64.  A scalar is accepted for d = 1."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 0:
            X = X[None]
        single = X.ndim == 1
        if single:
            X = X[None, :]
        idx = tile_indices(self.scale(X), self.tiles, self.offsets)
        return idx[0] if single else idx

    def __repr__(self) -> str:
        return (f"TileCoder(low={self.low.tolist()}, high={self.high.tolist()}, tiles={self.tiles.tolist()}, "
                f"tilings={self.tilings}) -> {self.n_features} features")
