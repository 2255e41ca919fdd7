"""Motion pairs from absolute poses, and the relative motions A, B of each setup.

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

from .. import _core
from ..errors import DualQuatError

__all__ = ["PairStrategy", "Setup", "motions", "select_pairs"]

PairStrategy = Literal["spread", "all", "consecutive"]
Setup = Literal["eye-in-hand", "eye-to-hand"]
SETUPS = ("eye-in-hand", "eye-to-hand")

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


def motions(
    G: NDArray[np.float64], C: NDArray[np.float64], pairs: NDArray[np.intp], setup: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Relative motions ``A_k X = X B_k`` (unit dual quaternions ``(M, 8)``) for pose pairs.

    Parameters
    ----------
    G : (N, 8) unit dual quaternions of ``T_base_gripper``.
    C : (N, 8) unit dual quaternions of ``T_camera_target``.
    pairs : (M, 2) station indices (i, j).
    setup : "eye-in-hand" or "eye-to-hand".

    Notes
    -----
    eye-in-hand, ``G_i X C_i = Y`` for all i, so ``A = G_i⁻¹ G_j`` (the gripper's
    motion in its own frame) and ``B = C_i C_j⁻¹`` (the camera's); X = T_gripper_camera.

    eye-to-hand, ``X C_i = G_i Y``, so ``A = G_j G_i⁻¹`` (the gripper's motion in the
    base frame) and ``B = C_j C_i⁻¹``; X = T_base_camera.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    Gi, Gj, Ci, Cj = G[i], G[j], C[i], C[j]
    if setup == "eye-in-hand":
        return _core.dqmul(_core.dqconj(Gi), Gj), _core.dqmul(Ci, _core.dqconj(Cj))
    if setup == "eye-to-hand":
        return _core.dqmul(Gj, _core.dqconj(Gi)), _core.dqmul(Cj, _core.dqconj(Ci))
    raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
