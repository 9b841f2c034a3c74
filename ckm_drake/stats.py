"""Small-sample statistics for trial tables such as the paper's Table 5: success k/n with a Wilson score
interval, and a mean time with Student's t interval beside the paper's own convention (1.645 s / sqrt(n),
a 90 % normal interval, which is what its +/- figures are)."""

import math
from statistics import NormalDist, mean, stdev


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval for a success rate; (0, 1) when there are no trials."""
    if not 0 <= successes <= trials:
        raise ValueError(f"successes = {successes}; allowed: 0 to trials = {trials}")
    if trials == 0:
        return 0.0, 1.0
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z / (1 + z * z / trials) * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    return max(0.0, centre - half), min(1.0, centre + half)


def _t_cdf(t: float, dof: int) -> float:
    """Student's t distribution's CDF, by Simpson's rule on its density (dof >= 1)."""
    c = math.exp(math.lgamma((dof + 1) / 2) - math.lgamma(dof / 2)) / math.sqrt(dof * math.pi)

    def density(x: float) -> float:
        return c * (1 + x * x / dof) ** (-(dof + 1) / 2)

    if t < 0:
        return 1 - _t_cdf(-t, dof)
    n = 2000
    h = t / n
    area = density(0) + density(t) + sum((4 if k % 2 else 2) * density(k * h) for k in range(1, n))
    return 0.5 + area * h / 3


def t_quantile(p: float, dof: int) -> float:
    """The p quantile of Student's t with ``dof`` degrees of freedom (bisection on the CDF)."""
    if not 0 < p < 1 or dof < 1:
        raise ValueError(f"p = {p}, dof = {dof}; allowed: 0 < p < 1, dof >= 1")
    if p < 0.5:
        return -t_quantile(1 - p, dof)
    lo, hi = 0.0, 1.0
    while _t_cdf(hi, dof) < p:
        hi *= 2
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _t_cdf(mid, dof) < p else (lo, mid)
    return (lo + hi) / 2


def time_summary(times: list[float], confidence: float = 0.95) -> dict:
    """Mean, sample standard deviation, the t interval's half-width and the paper's 1.645 s / sqrt(n)."""
    n = len(times)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "t_half_width": None, "paper_half_width": None}
    if n == 1:
        return {"n": 1, "mean": times[0], "std": None, "t_half_width": None, "paper_half_width": None}
    s = stdev(times)
    return {
        "n": n,
        "mean": mean(times),
        "std": s,
        "t_half_width": t_quantile(0.5 + confidence / 2, n - 1) * s / math.sqrt(n),
        "paper_half_width": 1.645 * s / math.sqrt(n),
    }
