"""Trial statistics against published values and the paper's own Table 5."""

import pytest

from ckm_drake.stats import t_quantile, time_summary, wilson_interval


def test_wilson_interval_known_values():
    assert wilson_interval(5, 5) == pytest.approx((0.5655, 1.0), abs=1e-4)  # the paper's unplug: 5/5
    assert wilson_interval(3, 5) == pytest.approx((0.2307, 0.8824), abs=1e-4)  # its plug-in: 3/5
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(1 - hi) and lo == pytest.approx(0.4038, abs=1e-4)
    with pytest.raises(ValueError, match="successes = 6; allowed: 0 to trials = 5"):
        wilson_interval(6, 5)


def test_t_quantiles_match_the_tables():
    assert t_quantile(0.975, 1) == pytest.approx(12.706, abs=2e-3)
    assert t_quantile(0.975, 4) == pytest.approx(2.7764, abs=1e-4)
    assert t_quantile(0.95, 10) == pytest.approx(1.8125, abs=1e-4)
    assert t_quantile(0.975, 1000) == pytest.approx(1.9623, abs=1e-3)  # towards the normal's 1.96
    assert t_quantile(0.025, 4) == pytest.approx(-2.7764, abs=1e-4)


def test_table5_unplug_times_reproduce_the_papers_figure():
    """Unplug 61, 55, 62, 58, 57 s: mean 58.6, s = 2.88; the paper's +/- 2.12 is 1.645 s / sqrt(5)."""
    summary = time_summary([61, 55, 62, 58, 57])
    assert summary["mean"] == pytest.approx(58.6)
    assert summary["std"] == pytest.approx(2.881, abs=1e-3)
    assert summary["paper_half_width"] == pytest.approx(2.12, abs=0.01)
    assert summary["t_half_width"] == pytest.approx(2.7764 * 2.881 / 5**0.5, abs=1e-3)
    assert time_summary([])["mean"] is None and time_summary([3.0])["t_half_width"] is None
