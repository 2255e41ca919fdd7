"""Which station pairs form the motions of a calibration (the motions: :func:`.setups.motions`).

From N absolute poses, a motion is a pair of stations (i, j).  Which pairs:

- ``"all"``: every pair i < j, N (N - 1) / 2 motions;
- ``"consecutive"``: (0, 1), (1, 2), ..., N - 1 motions (poses recorded along a path);
- ``"spread"`` (the default): every pair while there are at most `max_pairs`; beyond
  that, pairs (i, i + k) for strides k spread evenly over 1 .. N/2, so that every
  pose takes part and short and long motions are both kept; about
  ``max(max_pairs, N)`` motions (thousands of poses stay fast).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import DualQuatError

__all__ = ["MAX_PAIRS", "PairStrategy", "evenly_spaced", "select_pairs"]

PairStrategy = Literal["spread", "all", "consecutive"]

#: Default cap on the number of motion pairs.
MAX_PAIRS = 2000


def select_pairs(n: int, strategy: str = "spread", max_pairs: int = MAX_PAIRS) -> NDArray[np.intp]:
    """Index pairs ``(M, 2)`` of stations (i, j), i != j, for N poses; see the module docstring."""
    if isinstance(max_pairs, bool) or not isinstance(max_pairs, int | np.integer) or max_pairs < 1:
        raise DualQuatError(f"Expected `max_pairs` to be a positive integer, got {max_pairs!r}.")
    if strategy == "consecutive":
        i = np.arange(n - 1)
        return np.stack([i, i + 1], axis=1)
    if strategy not in ("all", "spread"):
        raise DualQuatError(f"Expected `pairs` to be 'spread', 'all' or 'consecutive', got {strategy!r}.")
    if strategy == "all" or n * (n - 1) // 2 <= max_pairs:
        iu, ju = np.triu_indices(n, k=1)
        return np.stack([iu, ju], axis=1)
    # Beyond the cap: each pose i pairs with i + k for m strides k (m = max_pairs // N,
    # at least 1), the strides cycling through a set spread evenly over 1 .. N/2, so that
    # short and long motions are both kept and every pose takes part.
    m = max(1, max_pairs // n)
    strides = np.unique(np.round(np.linspace(1, n // 2, max(m, min(16, n // 2)))).astype(np.intp))
    i = np.repeat(np.arange(n), m)
    k = strides[(i * m + np.tile(np.arange(m), n)) % len(strides)]
    j = (i + k) % n
    pairs = np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)
    return np.unique(pairs, axis=0)


def evenly_spaced(n: int, most: int) -> NDArray[np.intp]:
    """At most `most` station indices of ``range(n)``, evenly spaced, first and last included (all when n <= most).

    The subset of the stations that enters a computation whose cost must not grow with
    N (noise estimation, hypothesis scoring, the convention check).
    """
    return np.linspace(0, n - 1, min(n, most)).astype(np.intp)
