"""Heart tracking: eq. 35, the Table 4 metrics, the reference, and a short end-to-end run."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ckm_drake.heart import centred_heart, heart_points, tracking_metrics
from systems.heart_reference import HeartReference


@pytest.mark.parametrize("n, step", [(42, 8), (82, 4), (162, 2), (322, 1)])
def test_heart_point_counts_and_eq35(n, step):
    pts = heart_points(n)
    assert pts.shape == (n, 2)
    top, bottom = pts[: n // 2], pts[n // 2 :]
    np.testing.assert_allclose(top[:, 0], np.arange(-80, 81, step))
    x = top[:, 0]
    np.testing.assert_allclose(top[:, 1], 60 - np.sqrt(1600 - (np.abs(x) - 40) ** 2))
    xb = bottom[:, 0]
    np.testing.assert_allclose(bottom[:, 1], 60 - 20 * (np.arccos(1 - np.abs(xb) / 40) - np.pi))
    assert top[0, 1] == pytest.approx(60.0) and top[n // 4, 1] == pytest.approx(60.0)  # x = -80 and 0
    assert bottom[n // 4, 1] == pytest.approx(60 + 20 * np.pi)  # the tip at x = 0
    mirrored = np.sort(np.round(pts * [-1, 1], 9), axis=0)
    np.testing.assert_allclose(mirrored, np.sort(np.round(pts, 9), axis=0))  # symmetric about x = 0


def test_centred_heart_is_centred():
    pts = centred_heart(82, (319.5, 239.5))
    np.testing.assert_allclose(0.5 * (pts.min(0) + pts.max(0)), [319.5, 239.5])


def test_bad_point_count():
    with pytest.raises(ValueError, match="num_points = 50; allowed: \\[42, 82, 162, 322\\]"):
        heart_points(50)


def test_metrics_on_known_errors():
    e = np.array([[3.0, -4.0], [0.0, 0.0], [-1.0, 2.0], [2.0, 2.0]])
    m = tracking_metrics(e)
    assert m["max_x"] == 3 and m["max_y"] == 4 and m["min_x"] == 0 and m["min_y"] == 0
    assert m["mean_x"] == pytest.approx(1.5) and m["mean_y"] == pytest.approx(2.0)
    assert m["rmse"] == pytest.approx(np.sqrt((25 + 0 + 5 + 8) / 4))
    with pytest.raises(ValueError, match="no frames"):
        tracking_metrics(np.zeros((0, 2)))


def test_reference_path_passes_the_points_mid_slot():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 20.0]])
    ref = HeartReference(pts, start_time=1.0, duration=3.0, mode="path")  # 1 s per point
    ctx = ref.CreateDefaultContext()

    def at(t):
        ctx.SetTime(t)
        return (
            ref.GetOutputPort("target").Eval(ctx).copy(),
            ref.GetOutputPort("desired_feature").Eval(ctx).copy(),
            ref.GetOutputPort("desired_feature_rate").Eval(ctx).copy(),
            ref.GetOutputPort("target_index").Eval(ctx)[0],
        )

    assert at(0.5)[3] == -1
    target, desired, rate, k = at(2.5)  # the middle of slot 1: on point 1
    assert k == 1
    np.testing.assert_allclose(target, [10, 0])
    np.testing.assert_allclose(desired, [10, 0], atol=1e-12)
    target, desired, rate, k = at(2.0)  # halfway between points 0 and 1
    np.testing.assert_allclose(desired, [5, 0])
    np.testing.assert_allclose(rate, [10, 0])
    points_ref = HeartReference(pts, 1.0, 3.0, mode="points")
    ctx = points_ref.CreateDefaultContext()
    ctx.SetTime(3.2)
    np.testing.assert_allclose(points_ref.GetOutputPort("desired_feature").Eval(ctx), [10, 20])
    np.testing.assert_allclose(points_ref.GetOutputPort("desired_feature_rate").Eval(ctx), [0, 0])


@pytest.mark.parametrize("controller", ["planar_map", "laser_ray"])
def test_short_heart_run_converges_and_writes_its_files(tmp_path, controller):
    scenario = (
        "{heart_duration: 12.0, first_points: 8, approach_time: 1.0, calibration_offsets: [-0.01, 0.01],"
        f" calibration_settle: 0.6, controller: {controller}}}"
    )
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "diagrams.cli",
            "heart",
            "--points",
            "42",
            "--runs",
            "1",
            "--jobs",
            "1",
            "--meshcat",
            "--out",
            str(tmp_path),
            "--scenario-text",
            scenario,
            "--json",
            str(tmp_path / "figures.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "RMSE" in r.stdout and "paper" in r.stdout  # the table, beside the paper's
    payload = json.loads((tmp_path / "figures.json").read_text())
    run = payload["results"]["42"]["runs"][0]
    assert run["points"] == 8 and run["frames"] >= 60 and run["missed_frames"] == 0
    # The model's own figures for the first 8 points at the full heart's pace: 4.75 px (planar map) and
    # 3.87 px (laser ray), as the whole 42-point heart's (4.63, 3.85); a loop that lags, oscillates or is
    # miscalibrated lands well above 5.5 px.
    assert run["rmse"] < 5.5
    # The rendered dot's true position is where the detector says (0.14 px RMS) and tracks as well.
    assert run["detection_rmse"] < 0.3 and abs(run["true_rmse"] - run["rmse"]) < 0.3
    # The robot's own slider-based tip estimate misses the simulated tip by millimetres, not by nothing.
    assert 0.2 < run["estimate_error"]["tip_rms_mm"] < 10 and payload["status"] == "complete"
    assert payload["calibration"]["residual_rms_m"] < 1e-3
    for name in ("heart_42.png", "heart_42_run1.csv", "heart_42_run1.html"):
        assert (tmp_path / name).stat().st_size > 0
    rows = (tmp_path / "heart_42_run1.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,target_index") and len(rows) > 50
    header = rows[0].split(",")
    data = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    col = {c: data[:, k] for k, c in enumerate(header)}
    on_heart = col["target_index"] >= 0
    true_dot = np.stack([col["true_x"], col["true_y"]], 1)[on_heart]
    target = np.stack([col["target_x"], col["target_y"]], 1)[on_heart]
    assert (
        np.isfinite(true_dot).all() and np.linalg.norm(true_dot - target, axis=1).max() < 25.0
    )  # 18 px here
    est = np.stack([col["est_x"], col["est_y"], col["est_z"]], 1)
    tip = np.stack([col["tip_x"], col["tip_y"], col["tip_z"]], 1)
    assert np.abs(tip[:, 2] - 0.67).max() < 0.01 and np.linalg.norm(est - tip, axis=1).max() < 0.02


def test_rendering_only_what_the_camera_sees_changes_nothing(tmp_path):
    """The heart window and the robot hidden under the screen (render_margin 16, the default) against whole
    frames of the whole scene (render_margin 0): the same frames logged, to the last digit."""
    short = (
        "{heart_duration: 12.0, first_points: 6, approach_time: 1.0, calibration_offsets: [-0.01, 0.01],"
        " calibration_settle: 0.4, render_margin: %s}"
    )
    logs = []
    for margin in (0, 16):
        out = tmp_path / str(margin)
        r = subprocess.run(
            [sys.executable, "-m", "diagrams.cli", "heart", "--points", "42", "--runs", "1", "--jobs", "1",
             "--out", str(out), "--scenario-text", short % margin],
            capture_output=True, text=True,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        logs.append((out / "heart_42_run1.csv").read_text())
    assert len(logs[0].splitlines()) > 60 and logs[0] == logs[1]
