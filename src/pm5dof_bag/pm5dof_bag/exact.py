"""numpy's reductions over a series read block by block: the same numbers to the last bit, in bounded memory.

A run's figures reduce per-sample series (a coordinate's error, the position norm, a hop's latencies) that grow
with the run. ``pm5dof_bag.streaming`` spills them to a scratch file; these functions reduce such a file as
numpy would reduce the whole array in memory, reading a bounded block at a time:

- ``mean``: numpy adds a float64 array by pairwise summation (``pairwise_sum`` in numpy's ``loops_utils.h.src``:
  halves split at a multiple of 8 down to blocks of at most 128 elements, each added in 8 lanes then the lanes
  in a fixed tree). The split depends only on the length, known once the file is written, so the blocks' sums are
  computed as the file streams past and combined in numpy's tree;
- ``order_statistics``: the k-th smallest values exactly, by narrowing a histogram over the values until the
  candidates fit in memory; ``median`` and ``percentile`` then apply numpy's own formulas (the middle pair's
  mean; the ``linear`` method's index and interpolation).

``tests/bag/test_exact.py`` holds each against numpy on random arrays of many lengths.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

BLOCK = 128        # numpy's PW_BLOCKSIZE
READ = 1 << 18     # elements read at a time (2 MiB of float64)
CANDIDATES = 1 << 18  # values collected at most for an exact selection (2 MiB)


class FileSeries:
    """A series in a file of raw numbers (``dtype``), ``length`` of them; ``read(start, stop)`` an array."""

    def __init__(self, path, dtype, length: int):
        self.path, self.dtype, self.length = path, np.dtype(dtype), int(length)

    def read(self, start: int, stop: int) -> np.ndarray:
        count = max(0, min(stop, self.length) - start)
        with open(self.path, "rb") as handle:
            handle.seek(start * self.dtype.itemsize)
            return np.fromfile(handle, dtype=self.dtype, count=count)

    def blocks(self, start: int = 0, stop: int | None = None):
        stop = self.length if stop is None else stop
        for first in range(start, stop, READ):
            yield first, self.read(first, min(first + READ, stop))


class ArraySeries(FileSeries):
    """A series already in memory, read as a file's is."""

    def __init__(self, values: np.ndarray):
        self.values, self.dtype, self.length = values, values.dtype, len(values)

    def read(self, start: int, stop: int) -> np.ndarray:
        return self.values[start:min(stop, self.length)]


def _tree(n: int) -> tuple[np.ndarray, np.ndarray, list]:
    """numpy's pairwise blocks of an array of ``n``: their (starts, lengths) left to right, and the splits that
    made them, level by level (for each level, the parent of every node and whether it is a left child)."""
    starts, counts = np.array([0], dtype=np.int64), np.array([n], dtype=np.int64)
    levels = []
    while (counts > BLOCK).any():
        split = counts > BLOCK
        half = counts // 2
        half -= half % 8
        parent = np.repeat(np.arange(len(counts)), 1 + split)
        left = np.concatenate(([True], parent[1:] != parent[:-1]))
        starts = starts[parent] + np.where(left, 0, half[parent])
        counts = np.where(left, np.where(split[parent], half[parent], counts[parent]), (counts - half)[parent])
        levels.append((parent, left))
    return starts, counts, levels


def _leaf_sums(values: np.ndarray, lengths: int) -> np.ndarray:
    """numpy's sum of each row of ``values`` ((k, length)): 8 lanes, combined in its tree, then the rest."""
    count = values.shape[1]
    if count < 8:
        total = np.zeros(len(values))
        for i in range(count):
            total = total + values[:, i]
        return total
    whole = count - count % 8
    lanes = values[:, :8].copy()
    for i in range(8, whole, 8):
        lanes += values[:, i:i + 8]
    total = ((lanes[:, 0] + lanes[:, 1]) + (lanes[:, 2] + lanes[:, 3])) + \
        ((lanes[:, 4] + lanes[:, 5]) + (lanes[:, 6] + lanes[:, 7]))
    for i in range(whole, count):
        total = total + values[:, i]
    return total


def _combine(sums: np.ndarray, levels: list) -> float:
    """The pairwise tree over the blocks' sums, bottom up: each split node is its left half plus its right."""
    values = sums
    for parent, left in reversed(levels):
        up = np.empty(int(parent[-1]) + 1)
        up[parent[left]] = values[left]
        right = ~left
        up[parent[right]] = up[parent[right]] + values[right]
        values = up
    return float(values[0])


def sum_of(series: FileSeries, start: int = 0, stop: int | None = None, transform: Callable | None = None) -> float:
    """``np.add.reduce`` of ``transform(values[start:stop])`` (float64), to the bit."""
    stop = series.length if stop is None else stop
    if stop <= start:
        return 0.0
    return 0.0 + _pairwise_blocks(series, start, stop, transform)


def _pairwise_blocks(series: FileSeries, start: int, stop: int, transform: Callable | None) -> float:
    """The blocks' sums computed a read at a time, a read always ending on a block's end (no block is split)."""
    starts, counts, levels = _tree(stop - start)
    ends = starts + counts
    sums = np.empty(len(starts))
    at = position = 0
    while at < len(starts):
        done = max(at + 1, int(np.searchsorted(ends, position + READ, side="right")))
        block_end = int(ends[done - 1])
        block = series.read(start + position, start + block_end)
        block = block.astype(np.float64) if transform is None else transform(block)
        local, sizes = starts[at:done] - position, counts[at:done]
        for count in np.unique(sizes).tolist():
            rows = np.flatnonzero(sizes == count)
            sums[at + rows] = _leaf_sums(block[local[rows][:, None] + np.arange(count)], count)
        at, position = done, block_end
    return _combine(sums, levels)


def mean(series: FileSeries, start: int = 0, stop: int | None = None, transform: Callable | None = None):
    """``np.mean(transform(values[start:stop]))``, to the bit (NaN for none, as numpy gives with a warning)."""
    stop = series.length if stop is None else stop
    count = stop - start
    if count <= 0:
        return np.mean(np.zeros(0))
    return np.float64(sum_of(series, start, stop, transform) / count)


def rms(series: FileSeries, start: int = 0, stop: int | None = None) -> float:
    """``metrics.rms`` of ``values[start:stop]``: the root of the mean square, to the bit."""
    return float(np.sqrt(mean(series, start, stop, np.square)))


def maximum(series: FileSeries, start: int = 0, stop: int | None = None, transform: Callable | None = None):
    """``np.max(transform(values[start:stop]))`` (a NaN anywhere gives NaN, as numpy's)."""
    best = None
    for _, block in series.blocks(start, stop):
        block = block if transform is None else transform(block)
        top = np.max(block)
        best = top if best is None else np.maximum(best, top)
    if best is None:
        raise ValueError("zero-size array to reduction operation maximum which has no identity")
    return best


def order_statistics(series: FileSeries, ranks: list[int]) -> dict[int, int]:
    """The ``ranks``-th smallest values (0-based) of an integer series, exactly: a histogram over the values is
    narrowed to the bin that holds each rank until its values fit in memory, then those are partitioned."""
    found = {}
    for rank in sorted(set(ranks)):
        low, high, below = None, None, 0
        for _, block in series.blocks():
            low = block.min() if low is None else min(low, block.min())
            high = block.max() if high is None else max(high, block.max())
        low, high = int(low), int(high)
        target = rank
        while True:
            inside = 0
            candidates = []
            for _, block in series.blocks():
                chosen = block[(block >= low) & (block <= high)]
                inside += len(chosen)
                if inside <= CANDIDATES:
                    candidates.append(chosen)
            if inside <= CANDIDATES or low == high:
                if low == high:
                    found[rank] = low
                    break
                values = np.concatenate(candidates)
                found[rank] = int(np.partition(values, target)[target])
                break
            bins = 1 << 16
            shift = max(0, int(math.ceil(math.log2((high - low + 1) / bins))))
            counts = np.zeros(((high - low) >> shift) + 1, dtype=np.int64)
            for _, block in series.blocks():
                chosen = block[(block >= low) & (block <= high)]
                counts += np.bincount((chosen - low) >> shift, minlength=len(counts))
            cumulative = np.cumsum(counts)
            index = int(np.searchsorted(cumulative, target, side="right"))
            below = int(cumulative[index - 1]) if index else 0
            target -= below
            low, high = low + (index << shift), min(high, low + ((index + 1) << shift) - 1)
    return found


def median(series: FileSeries, scale: float):
    """``np.median(values / scale)`` of an integer series, to the bit."""
    n = series.length
    if n % 2:
        value = order_statistics(series, [n // 2])[n // 2] / scale
        return np.float64(np.float64(value) / 1)
    found = order_statistics(series, [n // 2 - 1, n // 2])
    low, high = found[n // 2 - 1] / scale, found[n // 2] / scale
    return np.float64((0.0 + low + high) / 2)


def percentile(series: FileSeries, q: float, scale: float):
    """``np.percentile(values / scale, q)`` (the ``linear`` method) of an integer series, to the bit."""
    n = series.length
    virtual = (n - 1) * np.true_divide(q, 100)
    previous = math.floor(virtual)
    if virtual >= n - 1:
        previous = following = n - 1
    elif virtual < 0:
        previous = following = 0
    else:
        following = previous + 1
    found = order_statistics(series, [previous, following])
    a, b = np.float64(found[previous] / scale), np.float64(found[following] / scale)
    gamma = np.float64(virtual - previous)
    difference = b - a
    if gamma >= 0.5:
        return np.float64(b - difference * (1 - gamma))
    return np.float64(a + difference * gamma)
