"""The velocity-kinematics experiment of section 3.2 as a report: tables beside Table 3, files in out/."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ckm_drake.params import RobotParams
from ckm_drake.velocity_sim import PAPER_TABLE3_MM, run_velocity_kinematics
from diagrams.checks import check_positive, writable_dir
from diagrams.runner import write_json

RUNS = [
    ("paper", "paper", "paper's 9 arc parameters (l free), position + tangent angles, open loop"),
    ("fixed_length", "paper", "fixed lengths (6 bending coords), position + tangent angles, closed loop"),
    ("fixed_length", "position", "fixed lengths (6 bending coords), position only, closed loop"),
]


def _format_table(direction: str, runs) -> str:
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
            e = run.errors[t] * 1000
            row += f" |      {e[0]:6.3f} {e[1]:6.3f} {e[2]:6.3f} "
        lines.append(row)
    for i, (_mode, _task, label) in enumerate(RUNS):
        sat = runs[i].saturated_steps
        lines.append(f"  run{i + 1}: {label}; steps held at a limit: {sat}")
    return "\n".join(lines)


def run_report(params: RobotParams, out_dir: str | Path = "out", dt: float = 1e-3, duration: float = 4.0):
    """Runs every controller in both directions; writes JSON, CSV and a plot; returns (payload, text).

    The settings are checked first; the files are written at the end, also when a run fails or is
    interrupted, but only once a run has finished (a refused or failed start keeps earlier files)."""
    check_positive("--dt", dt, "s")
    check_positive("--duration", duration, "s")
    if not 1e-5 <= dt <= 0.1 or dt >= duration:
        raise ValueError(f"--dt {dt}; allowed: 1e-05 to 0.1 s and shorter than --duration ({duration} s)")
    if duration > 60:
        raise ValueError(f"--duration {duration}; allowed: (0, 60] s (the reference leaves the workspace)")
    out = writable_dir("--out", out_dir)
    payload = {"experiment": "velocity_kinematics", "dt": dt, "duration": duration, "runs": []}
    texts, all_runs = [], []
    try:
        for direction in ("+y", "+x"):
            runs = []
            for mode, task, label in RUNS:
                run = run_velocity_kinematics(
                    params, direction, mode=mode, task=task, dt=dt, duration=duration
                )
                runs.append(run)
                payload["runs"].append(
                    {
                        "direction": direction,
                        "mode": mode,
                        "task": task,
                        "label": label,
                        "times_s": run.times.tolist(),
                        "positions_mm": (run.positions * 1000).tolist(),
                        "errors_mm": (run.errors * 1000).tolist(),
                        "max_abs_error_mm": float(np.abs(run.errors).max() * 1000),
                        "steps_at_limit": run.saturated_steps,
                    }
                )
            all_runs.append((direction, runs))
            if duration >= 4.0:
                texts.append(_format_table(direction, runs))
    finally:
        if payload["runs"]:
            _write(out, payload)
    _plot(all_runs, out / "velocity_kinematics.png")
    text = "\n\n".join(texts) + f"\n\nwrote {out}/velocity_kinematics.json, .csv, .png"
    return payload, text


def _write(out: Path, payload: dict) -> None:
    write_json(out / "velocity_kinematics.json", payload)
    with open(out / "velocity_kinematics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["direction", "mode", "task", "t_s", "x_mm", "y_mm", "z_mm", "ex_mm", "ey_mm", "ez_mm"])
        for r in payload["runs"]:
            for t, p, e in zip(r["times_s"], r["positions_mm"], r["errors_mm"], strict=True):
                w.writerow([r["direction"], r["mode"], r["task"], t, *p, *e])


def _plot(all_runs, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (direction, runs) in zip(axes, all_runs, strict=False):
        for run, (_, _, label) in zip(runs, RUNS, strict=True):
            ax.plot(run.times, np.linalg.norm(run.errors, axis=1) * 1000, "o-", label=label)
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
