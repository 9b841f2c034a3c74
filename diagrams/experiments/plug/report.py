"""The plug experiment's report: Table 5 beside the paper's, the per-trial plot (the paper's Fig. 21-22)."""

from collections import Counter
from pathlib import Path

import numpy as np

from ckm_drake.plug_task import Phase
from ckm_drake.stats import time_summary, wilson_interval
from diagrams.runner import estimate_summary

PAPER_TABLE5 = {
    "unplug": {"successes": 5, "trials": 5, "times_s": [61, 55, 62, 58, 57], "reported": "58 +/- 2.12 s"},
    "plugin": {"successes": 3, "trials": 5, "times_s": [88, 80, 75], "reported": "83 +/- 6.87 s"},
}
"""Table 5 (section 3.4): success and time per successful trial, the paper's 90 % 'confidence' figures."""


def summarize(task: str, trials: list[dict]) -> dict:
    """Success k/n with a 95 % Wilson interval; time of the successes as mean, 1.645 s / sqrt(n) (the
    paper's convention) and a 95 % t interval; the failures by reason."""
    successes = sum(1 for t in trials if t["success"])
    times = [t["time_s"] for t in trials if t["success"] and t["time_s"] is not None]
    return {
        "successes": successes,
        "trials": len(trials),
        "success_wilson_95": list(wilson_interval(successes, len(trials))) if trials else None,
        "time_s": time_summary(times),
        "failures": dict(Counter(t["reason"] for t in trials if not t["success"])),
        **estimate_summary(trials),
        "paper": PAPER_TABLE5[task] | {"time_s": time_summary(PAPER_TABLE5[task]["times_s"])},
    }


def _time(summary: dict) -> str:
    if not summary["n"]:
        return "-"
    if summary["n"] == 1:
        return f"{summary['mean']:.1f} s (n = 1)"
    return (
        f"{summary['mean']:.1f} +/- {summary['paper_half_width']:.2f} s "
        f"(t95 +/- {summary['t_half_width']:.2f})"
    )


def format_table(results: dict) -> str:
    lines = [
        "Eye-in-hand unplug / plug-in (Table 5): ours (simulated) beside the paper's",
        f"{'task':>7} | {'success':>7} {'Wilson 95 %':>13} | {'time per success':>40} | failures",
    ]
    for task, r in results.items():
        lo, hi = r["success_wilson_95"] or (np.nan, np.nan)
        failures = ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "-"
        lines.append(
            f"{task:>7} | {r['successes']:>3}/{r['trials']:<3} [{lo:4.2f}, {hi:4.2f}] | "
            f"{_time(r['time_s']):>40} | {failures}"
        )
        p = r["paper"]
        plo, phi = wilson_interval(p["successes"], p["trials"])
        lines.append(
            f"{'paper':>7} | {p['successes']:>3}/{p['trials']:<3} [{plo:4.2f}, {phi:4.2f}] | "
            f"{p['reported'] + ' (rows: ' + _time(p['time_s']).split(' (')[0] + ')':>40} |"
        )
    lines.append(
        "Time: from the end of the settle to the end of the retreat, simulated seconds. The paper's +/- is "
        "1.645 s / sqrt(n) (a z interval); t95 is the 95 % t interval."
    )
    return "\n".join(lines)


def plot_trial(path: Path, data, columns: list[str], title: str) -> None:
    """Feature error and the camera's linear velocity over time, phases shaded (the paper's Fig. 21-22)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col = {c: data[:, k] for k, c in enumerate(columns)}
    t = col["t_s"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a.plot(t, col["du_px"], label="u error [px]")
    a.plot(t, col["dv_px"], label="v error [px]")
    a.set_ylabel("feature error [px]")
    for name in ("vx", "vy", "vz"):
        b.plot(t, col[name] * 1000, label=f"{name} [mm/s]")
    b.set_ylabel("camera velocity [mm/s]")
    b.set_xlabel("t [s]")
    for ax in (a, b):
        phase = col["phase"]
        for p in Phase:
            sel = phase == int(p)
            if sel.any() and p in (Phase.ALIGN, Phase.STROKE, Phase.RETREAT):
                ax.axvspan(t[sel].min(), t[sel].max(), alpha=0.08, color={2: "b", 3: "g", 5: "r"}[int(p)])
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    a.set_title(title + " (shaded: align, stroke, retreat)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
