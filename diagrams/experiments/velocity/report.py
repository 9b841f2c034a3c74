"""The velocity-kinematics report: tables beside Table 3, the CSV of every run and a plot of the errors."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from diagrams.experiments.velocity.simulation import PAPER_TABLE3_MM

RUNS = [
    ("paper", "paper", "paper's 9 arc parameters (l free), position + tangent angles, open loop"),
    ("fixed_length", "paper", "fixed lengths (6 bending coords), position + tangent angles, closed loop"),
    ("fixed_length", "position", "fixed lengths (6 bending coords), position only, closed loop"),
]


def format_table(direction: str, runs: list[dict]) -> str:
    """One direction's runs beside Table 3 (the whole-second rows of a run that lasts 4 s or more)."""
    lines = [f"Velocity kinematics, 20 mm/s along {direction} (mm; error = reference - reached)"]
    header = f"{'t':>3} | {'paper X':>8} {'Y':>8} {'Z':>8} {'Xerr':>6} {'Yerr':>6} {'Zerr':>6}"
    for i in range(len(runs)):
        header += f" | run{i + 1} {'Xerr':>6} {'Yerr':>6} {'Zerr':>6} "
    lines.append(header)
    for t, paper_row in enumerate(PAPER_TABLE3_MM[direction]):
        x, y, z, *err = paper_row
        err_txt = " ".join(f"{e:6.2f}" if e is not None else f"{'-':>6}" for e in err)
        row = f"{t:3d} | {x:8.1f} {y:8.2f} {z:8.1f} {err_txt}"
        for run in runs:
            e = run["errors_mm"][t]
            row += f" |      {e[0]:6.3f} {e[1]:6.3f} {e[2]:6.3f} "
        lines.append(row)
    for i, (_mode, _task, label) in enumerate(RUNS):
        sat = runs[i]["steps_at_limit"]
        lines.append(f"  run{i + 1}: {label}; steps held at a limit: {sat}")
    return "\n".join(lines)


def write_csv(path: Path, runs: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["direction", "mode", "task", "t_s", "x_mm", "y_mm", "z_mm", "ex_mm", "ey_mm", "ez_mm"])
        for r in runs:
            for t, p, e in zip(r["times_s"], r["positions_mm"], r["errors_mm"], strict=True):
                w.writerow([r["direction"], r["mode"], r["task"], t, *p, *e])


def plot(runs: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directions = list(dict.fromkeys(r["direction"] for r in runs))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, direction in zip(axes, directions, strict=False):
        for run in (r for r in runs if r["direction"] == direction):
            ax.plot(run["times_s"], np.linalg.norm(run["errors_mm"], axis=1), "o-", label=run["label"])
        paper = np.array(
            [[e if e is not None else 0.0 for e in row[3:]] for row in PAPER_TABLE3_MM[direction]]
        )
        ax.plot(range(len(paper)), np.linalg.norm(paper, axis=1), "k--", label="paper (Table 3)")
        ax.set_title(f"tip error, 20 mm/s along {direction}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("|reference - reached| [mm]")
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
