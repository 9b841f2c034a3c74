"""The heart experiment's report: Table 4 beside the paper's, the averages, the plot, the scenario summary."""

from pathlib import Path

import numpy as np

from ckm_drake.heart import PAPER_TABLE4
from diagrams.runner import estimate_summary

TABLE_KEYS = ["max_x", "max_y", "min_x", "min_y", "mean_x", "mean_y", "rmse", "true_rmse"]


def _mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def average(runs: list[dict]) -> dict:
    """Table 4's figures averaged over the runs, and the slider-based tip estimate's error [mm]."""
    avg = {k: _mean(r[k] for r in runs) for k in TABLE_KEYS}
    return avg | estimate_summary(runs)


def _f(value, width: int) -> str:
    return f"{value:{width}.2f}" if value is not None else f"{'-':>{width}}"


def format_table(results: dict) -> str:
    lines = [
        "Heart tracking (Table 4), pixels; ours averaged over the runs, paper's beside",
        f"{'points':>6} | {'max x':>6} {'max y':>6} | {'min x':>5} {'min y':>5} | "
        f"{'mean x':>6} {'mean y':>6} | {'RMSE':>5} {'paper':>6} | {'true':>5} | {'est. mm':>7}",
    ]
    for n, res in results.items():
        a, p = res["average"], PAPER_TABLE4[int(n)]
        lines.append(
            f"{n:>6} | {a['max_x']:6.2f} {a['max_y']:6.2f} | {a['min_x']:5.2f} {a['min_y']:5.2f} | "
            f"{a['mean_x']:6.2f} {a['mean_y']:6.2f} | {a['rmse']:5.2f} {p['rmse']:6.2f} | "
            f"{_f(a['true_rmse'], 5)} | {_f(a['estimate_error_rms_mm'], 7)}"
        )
        lines.append(
            f"{'paper':>6} | {p['max_x']:6.2f} {p['max_y']:6.2f} | {p['min_x']:5.2f} {p['min_y']:5.2f} | "
            f"{p['mean_x']:6.2f} {p['mean_y']:6.2f} |"
        )
    lines.append("'true': RMSE of the rendered dot's true position (no detection noise) against the target.")
    lines.append(
        "'est. mm': RMS distance of the robot's own tip estimate (from its sliders, as on the hardware) from "
        "the simulated tip: what a controller reading it would miss."
    )
    return "\n".join(lines)


def plot_run(path: Path, data, num_points: int) -> None:
    """The target points and the detected laser path of one run (columns as the run's CSV)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # t, index, target x, y, dot x, y: the first columns of the heart log
    fig, ax = plt.subplots(figsize=(6, 5))
    track = data[data[:, 1] >= 0]
    ax.plot(track[:, 2], track[:, 3], "k.", ms=4, label="target points")
    ax.plot(track[:, 4], track[:, 5], "r-", lw=1, label="laser dot (detected)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"heart tracking, {num_points} points")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
