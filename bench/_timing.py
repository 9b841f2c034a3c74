"""The one timing helper the benchmarks share: the median of repeated calls, after a warm-up."""

import statistics
import time


def median_seconds(f, repeats: int, warmup: int = 5) -> float:
    for _ in range(warmup):
        f()
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        samples.append(time.perf_counter() - t)
    return statistics.median(samples)
