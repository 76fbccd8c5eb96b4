"""The block-by-block reductions of ``pm5dof_bag.exact`` against numpy's own over the whole array in memory: the
same bits for means (numpy's pairwise summation), maxima, medians and percentiles, over lengths around every
boundary of numpy's blocks and of the reader's, and values of many magnitudes."""
import struct

import numpy as np
import pytest

from pm5dof_bag import exact

LENGTHS = [1, 2, 7, 8, 9, 15, 16, 17, 127, 128, 129, 130, 255, 256, 257, 1000, 1023, 1024, 4097, 65_537,
           (1 << 20) - 1, (1 << 20) + 9, 2_500_003]


def bits(value) -> bytes:
    return struct.pack("<d", float(value))


def series_of(tmp_path, values, name="s"):
    path = tmp_path / f"{name}.bin"
    values.tofile(path)
    return exact.FileSeries(path, values.dtype, len(values))


@pytest.fixture(autouse=True)
def small_reads(monkeypatch):
    monkeypatch.setattr(exact, "READ", 1 << 16)  # several reads for the longer series
    monkeypatch.setattr(exact, "CANDIDATES", 1 << 12)  # the histogram narrowed several times


@pytest.mark.parametrize("n", LENGTHS)
def test_mean_and_max_are_numpys(tmp_path, n):
    generator = np.random.default_rng(n)
    values = generator.standard_normal(n) * 10.0 ** generator.integers(-9, 3, size=n)
    series = series_of(tmp_path, values)
    assert bits(exact.mean(series)) == bits(np.mean(values))
    assert bits(exact.mean(series, transform=np.square)) == bits(np.mean(values ** 2))
    assert bits(exact.maximum(series, transform=np.abs)) == bits(np.max(np.abs(values)))
    start = n // 3
    assert bits(exact.mean(series, start)) == bits(np.mean(values[start:]))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 99, 100, 101, 5000, 65_536, 300_001])
def test_median_and_percentile_are_numpys(tmp_path, n):
    generator = np.random.default_rng(n + 1)
    values = generator.integers(-5_000_000, 80_000_000, size=n)
    values[: n // 4] = 1_234_567  # many equal values, as latencies have
    series = series_of(tmp_path, values)
    assert bits(exact.median(series, 1e6)) == bits(np.median(values / 1e6))
    for q in (99, 50, 0, 100, 37.5):
        assert bits(exact.percentile(series, q, 1e6)) == bits(np.percentile(values / 1e6, q)), q
    assert bits(exact.maximum(series, transform=lambda v: v / 1e6)) == bits(np.max(values / 1e6))
