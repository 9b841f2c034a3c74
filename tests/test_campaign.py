"""``ckm campaign``: the plan (sweeps, seeds, keys), the summary's statistics, and short real campaigns on
both engines: the same trials give the same results, a rerun skips what is finished, an error is recorded,
a stop signal keeps every finished trial."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import all_gone, descendants

from ckm_drake.stats import wilson_interval
from diagrams.campaign.plan import make_plan, parse_sweep
from diagrams.campaign.summary import summarize
from diagrams.experiments.heart.scenario import load_scenario, validate_scenario

SHORT = (
    "{heart_duration: 12.0, first_points: 4, approach_time: 0.5, calibration_offsets: [-0.01, 0.01],"
    " calibration_settle: 0.4}"
)
"""A heart trial of about 3 s simulated: the first 4 points of the 42-point heart at its full pace."""
VARYING = {"wall_s", "real_time_factor", "host", "pid", "finished_at"}


def campaign(*argv, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "diagrams.cli", "campaign", *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_a_sweep_grid_runs_every_variant_on_the_same_seeds_and_keys_name_what_runs():
    base = load_scenario(text=SHORT)
    sweeps = [parse_sweep("gain=3,4.5"), parse_sweep("robot.physical.spring_rate=2000,4000,8000")]
    assert sweeps[1].values == (2000, 4000, 8000)
    specs = make_plan("heart", base, validate_scenario, sweeps, [{"points": 42}], 3, 10)
    assert len(specs) == 2 * 3 * 3
    assert len({s.key for s in specs}) == len(specs)  # every trial its own key
    variants = {tuple(s.variant.items()) for s in specs}
    assert len(variants) == 6
    for v in variants:  # the same seeds in every variant
        assert sorted(s.seed for s in specs if tuple(s.variant.items()) == v) == [10, 11, 12]
    s = next(s for s in specs if s.variant == {"gain": 4.5, "robot.physical.spring_rate": 8000})
    assert s.scenario.gain == 4.5 and s.scenario.robot.physical.spring_rate == 8000
    assert s.scenario.heart_duration == 12.0  # the base scenario's other fields kept
    assert base.gain == 4.0  # and the base itself untouched
    again = make_plan("heart", base, validate_scenario, sweeps, [{"points": 42}], 3, 10)
    assert [s.key for s in again] == [s.key for s in specs]  # stable: a rerun finds them
    other = make_plan("heart", load_scenario(text=SHORT.replace("0.4}", "0.5}")), validate_scenario,
                      sweeps, [{"points": 42}], 3, 10)  # fmt: skip
    assert not {s.key for s in other} & {s.key for s in specs}  # another scenario: nothing reused


def _record(variant, success, rmse, status="done"):
    return {"key": f"{variant}{rmse}", "variant": {"gain": variant}, "case": {"points": 42}, "seed": 0,
            "status": status, "success": success, "reason": "" if success else "slow",
            "metrics": {"rmse": rmse} if status == "done" else {}}  # fmt: skip


def test_the_summary_gives_wilson_and_t_intervals_per_sweep_value():
    records = [_record(3, True, r) for r in (4.0, 4.2, 4.4, 4.6, 4.8)]
    records += [_record(4, k < 2, 5.0) for k in range(4)] + [_record(4, None, None, "error")]
    g3, g4 = summarize("heart", records)
    assert (g3["successes"], g3["trials"], g4["successes"], g4["trials"], g4["errors"]) == (5, 5, 2, 4, 1)
    assert g4["failures"] == {"slow": 2}
    assert g4["success_wilson_95"] == pytest.approx(wilson_interval(2, 4))
    # 5/5: Wilson's lower bound n / (n + z^2) = 5 / 8.84
    assert g3["success_wilson_95"][0] == pytest.approx(5 / (5 + 1.959964**2), rel=1e-5)
    m = g3["metrics"]["rmse"]
    s = math.sqrt(sum((x - 4.4) ** 2 for x in (4.0, 4.2, 4.4, 4.6, 4.8)) / 4)
    assert m["mean"] == pytest.approx(4.4) and m["std"] == pytest.approx(s)
    assert m["t_half_width"] == pytest.approx(2.776445 * s / math.sqrt(5), rel=1e-4)  # t(0.975, 4)
    assert g4["metrics"]["rmse"]["t_half_width"] == pytest.approx(0.0)


def _trials(folder):
    return {p.stem: json.loads(p.read_text()) for p in (folder / "trials").glob("*.json")}


def test_a_campaign_resumes_and_gives_the_same_trials_on_local_processes_and_on_ray(tmp_path):
    local, ray = tmp_path / "local", tmp_path / "ray"
    argv = ["heart", "--trials", "2", "--sweep", "gain=3,5", "--seed", "4", "--scenario-text", SHORT]
    r = campaign(*argv, "--out", local, "--jobs", "2")
    assert r.returncode == 0, r.stderr
    assert "gain=3" in r.stdout and "gain=5" in r.stdout and "Wilson" in r.stdout
    first = _trials(local)
    assert len(first) == 4 and all(t["status"] == "done" for t in first.values())
    assert sorted(t["seed"] for t in first.values()) == [4, 4, 5, 5]
    for key, t in first.items():  # each trial's figures recomputed from its own CSV, frame by frame
        with open(local / "trials" / f"{key}.csv") as f:
            rows = [r for r in csv.DictReader(f) if 0 <= float(r["target_index"]) < 4 and float(r["valid"])]
        e = np.array([[float(r["dot_x"]) - float(r["target_x"]), float(r["dot_y"]) - float(r["target_y"])]
                      for r in rows])  # fmt: skip
        assert t["metrics"]["frames"] == len(rows) > 20
        assert t["metrics"]["rmse"] == pytest.approx(np.sqrt(np.mean(np.sum(e**2, 1))), rel=1e-9)
        assert t["success"] == (t["metrics"]["rmse"] < 7.74)  # the paper's 42-point RMSE
    summary = json.loads((local / "campaign.json").read_text())
    assert summary["status"] == "complete" and summary["finished_trials"] == 4
    assert [g["trials"] for g in summary["groups"]] == [2, 2]
    for name in ("summary.csv", "trials.csv", "campaign.png"):
        assert (local / name).stat().st_size > 0
    assert len((local / "trials.csv").read_text().splitlines()) == 5

    mtimes = {p.name: p.stat().st_mtime_ns for p in (local / "trials").iterdir()}
    r = campaign(*argv, "--out", local, "--jobs", "2", "--trials", "3")  # one more seed per variant
    assert r.returncode == 0, r.stderr
    assert "resuming: 4 of 6 trials already finished" in r.stderr
    assert all((local / "trials" / n).stat().st_mtime_ns == t for n, t in mtimes.items())  # not rerun
    assert len(_trials(local)) == 6
    assert json.loads((local / "campaign.json").read_text())["skipped_trials"] == 4

    r = campaign(*argv, "--out", ray, "--engine", "ray", "--jobs", "2")
    assert r.returncode == 0, r.stderr
    on_ray = _trials(ray)
    assert on_ray.keys() == first.keys()
    for key, trial in first.items():  # trial by trial, every figure the same
        other = on_ray[key]
        assert {k: v for k, v in trial["metrics"].items() if k not in VARYING | {"csv"}} == {
            k: v for k, v in other["metrics"].items() if k not in VARYING | {"csv"}
        }, key
        assert trial["success"] == other["success"] and trial["pid"] != other["pid"]
    assert json.loads((ray / "campaign.json").read_text())["engine"] == "ray"


def test_a_trial_that_fails_is_recorded_with_its_error_and_retried_on_a_rerun(tmp_path):
    blind = SHORT[:-1] + ", camera: {rpy_deg: [0.0, 0.0, 0.0]}}"  # the camera looks up, away from the dot
    r = campaign("heart", "--trials", "1", "--out", tmp_path, "--jobs", "1", "--scenario-text", blind)
    assert r.returncode == 0, r.stderr
    (trial,) = _trials(tmp_path).values()
    assert trial["status"] == "error" and "camera saw the laser dot at 0 of 4 poses" in trial["error"]
    summary = json.loads((tmp_path / "campaign.json").read_text())
    assert summary["error_trials"] == 1 and summary["groups"][0]["errors"] == 1
    r = campaign("heart", "--trials", "1", "--out", tmp_path, "--jobs", "1", "--scenario-text", blind)
    assert "1 trials that ended in an error last time run again" in r.stderr


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_stopped_campaign_keeps_its_finished_trials_and_resumes(tmp_path, signum):
    argv = [sys.executable, "-m", "diagrams.cli", "campaign", "heart", "--trials", "6", "--jobs", "2",
            "--out", str(tmp_path), "--scenario-text", SHORT]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while len(list((tmp_path / "trials").glob("*.json"))) < 1 and time.monotonic() < deadline:
        time.sleep(0.2)
    workers = descendants(proc.pid)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    assert "stopped by" in err
    kept = _trials(tmp_path)
    assert 1 <= len(kept) < 6
    summary = json.loads((tmp_path / "campaign.json").read_text())
    assert summary["status"].startswith("interrupted") and summary["finished_trials"] == len(kept)
    assert len(workers) >= 2 and all_gone(workers)  # no process left behind
    if signum == signal.SIGTERM:
        r = subprocess.run(argv, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0 and f"resuming: {len(kept)} of 6 trials" in r.stderr, r.stderr
        assert len(_trials(tmp_path)) == 6


def _ray_workers(pid: int) -> list[int]:
    """The Ray task processes under the campaign ``pid`` (named ``ray::run_spec`` by Ray)."""
    found = []
    for p in descendants(pid):
        try:
            with open(f"/proc/{p}/cmdline", "rb") as f:
                if f.read().startswith(b"ray::run_spec"):
                    found.append(p)
        except OSError:
            pass
    return found


def test_on_ray_a_lost_worker_is_retried_and_a_stop_leaves_no_ray_process(tmp_path):
    argv = [sys.executable, "-m", "diagrams.cli", "campaign", "heart", "--trials", "3", "--jobs", "2",
            "--engine", "ray", "--scenario-text", SHORT]  # fmt: skip
    proc = subprocess.Popen([*argv, "--out", str(tmp_path / "a")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while not _ray_workers(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)  # inside a trial
    for p in _ray_workers(proc.pid):
        os.kill(p, signal.SIGKILL)  # the worker lost mid-trial: Ray runs the trial again elsewhere
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    trials = _trials(tmp_path / "a")
    assert len(trials) == 3 and all(t["status"] == "done" for t in trials.values())

    proc = subprocess.Popen([*argv, "--out", str(tmp_path / "b")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while not _ray_workers(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    everything = descendants(proc.pid)  # Ray's own servers and its workers
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert len(everything) >= 3 and all_gone(everything, within=20)
