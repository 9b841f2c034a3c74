"""What the benchmarks share: the median of repeated calls after a warm-up, and the smoke setting.

``CKM_BENCH_SMOKE=1`` runs every benchmark at its smallest setting (a few repeats, small batches, short
runs): ``tests/test_bench.py`` uses it to check that each one still runs. Its figures mean nothing.
"""

import os
import statistics
import time

SMOKE = os.environ.get("CKM_BENCH_SMOKE") == "1"


def size(full: int, smoke: int = 3) -> int:
    """``full``, or ``smoke`` in a smoke run."""
    return smoke if SMOKE else full


def median_seconds(f, repeats: int, warmup: int = 5) -> float:
    repeats, warmup = size(repeats), size(warmup, 1)
    for _ in range(warmup):
        f()
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        samples.append(time.perf_counter() - t)
    return statistics.median(samples)
