"""Keeping the one-scene fast paths on the calling thread.

The one-scene paths handle arrays just big enough for OpenBLAS and ATen to split
them over threads; on a machine whose cores are busy (the robot's, or a training
job beside it) the threads wait for each other: one pair-layer product took 8 ms
instead of 1 ms with two BLAS threads, and the group classifier 12 ms instead of
0.8 ms with two torch threads. So the fast paths pin numpy's BLAS to one thread,
and use torch's vectorised kernels (about twice as fast as numpy's float32 exp)
only when torch itself runs on one thread, numpy's otherwise.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch
from threadpoolctl import ThreadpoolController

_blas = None


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with every loaded BLAS on one thread, then restore the counts
    (a few microseconds: the controller is built once)."""
    global _blas
    if _blas is None:
        _blas = ThreadpoolController().select(user_api="blas").lib_controllers
    changed = [(lib, n) for lib in _blas if (n := lib.num_threads) != 1]
    for lib, _ in changed:
        lib.set_num_threads(1)
    try:
        yield
    finally:
        for lib, n in changed:
            lib.set_num_threads(n)


def sigmoid_(x: np.ndarray) -> np.ndarray:
    """Logistic sigmoid of a contiguous float32 array, in place, on the calling thread."""
    if torch.get_num_threads() == 1:
        torch.sigmoid_(torch.from_numpy(x))
        return x
    with np.errstate(over="ignore"):  # exp(−x) = inf gives the right limit 0
        np.negative(x, out=x)
        np.exp(x, out=x)
        x += 1
        return np.reciprocal(x, out=x)


def relu_(x: np.ndarray) -> np.ndarray:
    """max(x, 0) of a contiguous float32 array, in place, on the calling thread (numpy's
    ``maximum`` is eight times slower than torch's kernel)."""
    if torch.get_num_threads() == 1:
        torch.relu_(torch.from_numpy(x))
        return x
    return np.maximum(x, 0, out=x)


def tanh(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``np.tanh`` of a contiguous float32 array (``out`` contiguous too), by torch above 4096
    elements when torch runs on one thread (numpy's is faster on smaller arrays)."""
    if x.size < 4096 or torch.get_num_threads() != 1:
        return np.tanh(x, out=out)
    if out is None:
        return torch.tanh(torch.from_numpy(x)).numpy()
    torch.tanh(torch.from_numpy(x), out=torch.from_numpy(out))
    return out


def exp_(x: np.ndarray) -> np.ndarray:
    """exp of a contiguous float array, in place, on the calling thread."""
    if torch.get_num_threads() == 1:
        torch.exp_(torch.from_numpy(x))
        return x
    return np.exp(x, out=x)
