"""A campaign's summary per sweep value and case: success k/n with a 95 % Wilson interval, each metric's mean
with a 95 % t interval, the failures by reason, the errors; as a table, CSV rows and a plot of each metric
against the swept value."""

import csv
import math
from collections import Counter
from pathlib import Path

from ckm_drake.stats import time_summary, wilson_interval
from diagrams.experiments import registry


def _metrics(experiment: str) -> list[str]:
    """The metrics summarized per group (the experiment's ``campaign_metrics``)."""
    return list(registry.get(experiment).campaign_metrics)


def _label(mapping: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in mapping.items()) or "-"


def summarize(experiment: str, records: list[dict]) -> list[dict]:
    """One entry per (variant, case), in the order the records' groups first appear."""
    groups: dict = {}
    for r in records:
        groups.setdefault((_label(r["variant"]), _label(r["case"])), []).append(r)
    out = []
    for (variant, case), rs in groups.items():
        done = [r for r in rs if r["status"] == "done"]
        successes = sum(1 for r in done if r["success"])
        metrics = {}
        for name in _metrics(experiment):
            values = [r["metrics"].get(name) for r in done]
            values = [v for v in values if isinstance(v, int | float) and math.isfinite(v)]
            metrics[name] = time_summary(values)
        out.append(
            {
                "variant": rs[0]["variant"],
                "case": rs[0]["case"],
                "label": f"{variant} | {case}",
                "trials": len(done),
                "errors": len(rs) - len(done),
                "successes": successes,
                "success_rate": successes / len(done) if done else None,
                "success_wilson_95": list(wilson_interval(successes, len(done))) if done else None,
                "failures": dict(Counter(r["reason"] for r in done if not r["success"])),
                "metrics": metrics,
            }
        )
    return out


def _mean(summary: dict) -> str:
    if not summary["n"]:
        return "-"
    if summary["t_half_width"] is None:
        return f"{summary['mean']:.3g}"
    return f"{summary['mean']:.3g} +/- {summary['t_half_width']:.2g}"


def format_table(experiment: str, groups: list[dict], success_means: str) -> str:
    """The summary as text: one row per group."""
    metrics = _metrics(experiment)
    names = metrics[:3] + [m for m in metrics[3:] if m == "real_time_factor"]
    header = ["sweep", "case", "success k/n [95 % Wilson]"] + [f"{n} (t95)" for n in names] + ["errors"]
    rows = []
    for g in groups:
        lo, hi = g["success_wilson_95"] or (0.0, 1.0)
        rows.append(
            [_label(g["variant"]), _label(g["case"]), f"{g['successes']}/{g['trials']} [{lo:.2f}, {hi:.2f}]"]
            + [_mean(g["metrics"][n]) for n in names]
            + [str(g["errors"])]
        )
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]
    lines = [" | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in [header, *rows]]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    failures = [f"  {g['label']}: {g['failures']}" for g in groups if g["failures"]]
    text = "\n".join(lines) + f"\nsuccess: {success_means}"
    return text + ("\nfailures by reason:\n" + "\n".join(failures) if failures else "")


def write_csv(path: Path, groups: list[dict]) -> None:
    """One row per group: its sweep values, case, success and every metric's n, mean and half-width."""
    fields = sorted({k for g in groups for k in g["variant"]} | {k for g in groups for k in g["case"]})
    metric_names = list(groups[0]["metrics"]) if groups else []
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            fields
            + ["trials", "errors", "successes", "success_rate", "wilson_lo", "wilson_hi"]
            + [f"{m}_{s}" for m in metric_names for s in ("n", "mean", "t95")]
        )
        for g in groups:
            lo, hi = g["success_wilson_95"] or (None, None)
            w.writerow(
                [{**g["variant"], **g["case"]}.get(k) for k in fields]
                + [g["trials"], g["errors"], g["successes"], g["success_rate"], lo, hi]
                + [g["metrics"][m][s] for m in metric_names for s in ("n", "mean", "t_half_width")]
            )


def write_trials_csv(path: Path, records: list[dict]) -> None:
    """One row per trial: key, sweep values, case, seed, status, success, reason, error, metrics."""
    fields = sorted({k for r in records for k in r["variant"]} | {k for r in records for k in r["case"]})
    metric_names = sorted({k for r in records for k in r["metrics"]})
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["key", *fields, "seed", "status", "success", "reason", "error", "wall_s", *metric_names])
        for r in records:
            w.writerow(
                [r["key"]]
                + [{**r["variant"], **r["case"]}.get(k) for k in fields]
                + [r["seed"], r["status"], r["success"], r["reason"], r["error"], r["wall_s"]]
                + [r["metrics"].get(m) for m in metric_names]
            )


def plot(path: Path, experiment: str, groups: list[dict], sweep_fields: list[str]) -> None:
    """Success rate (with its Wilson interval) and each metric (with its t interval) against the first
    swept field's value, one line per case and other sweep values; without sweeps, against the case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["success_rate", *_metrics(experiment)]
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.2), squeeze=False)
    x_field = sweep_fields[0] if sweep_fields else None
    lines: dict = {}
    for g in groups:
        x = g["variant"][x_field] if x_field else _label(g["case"])
        rest = {k: v for k, v in g["variant"].items() if k != x_field} | (g["case"] if x_field else {})
        lines.setdefault(_label(rest), []).append((x, g))
    numeric = x_field is not None and all(
        isinstance(x, int | float) and not isinstance(x, bool) for pts in lines.values() for x, _ in pts
    )
    for ax, name in zip(axes[0], names, strict=True):
        for line, pts in lines.items():
            xs, ys, lo, hi = [], [], [], []
            for x, g in pts:
                if name == "success_rate":
                    if g["success_rate"] is None:
                        continue
                    y, (a, b) = g["success_rate"], g["success_wilson_95"]
                else:
                    m = g["metrics"][name]
                    if not m["n"]:
                        continue
                    y, half = m["mean"], m["t_half_width"] or 0.0  # one trial: no interval
                    a, b = y - half, y + half
                xs.append(x if numeric else str(x))
                ys.append(y)
                lo.append(y - a)
                hi.append(b - y)
            if xs:
                ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, label=line)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(x_field or "case", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.tick_params(axis="x", labelrotation=30)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
