"""Meshcat recordings in a real headless browser (Debian's Chromium): the robot is drawn and fills the view.

Skipped where Chromium is absent (Debian: apt-get install chromium); the test installs nothing."""

import subprocess
import sys

import cv2
import numpy as np
import pytest

from diagrams import browser

pytestmark = pytest.mark.skipif(
    browser.chromium() is None, reason="no chromium here (Debian: apt-get install chromium)"
)


def screenshot(html, png, tmp_path):
    browser.screenshot(html, png, tmp_path / "profile")
    return cv2.imread(str(png))[:, :, ::-1]


def plates(rgb):
    """Pixels of the plates' orange (0.85, 0.55, 0.2), shaded a little either way."""
    r, g, b = (rgb[..., k].astype(int) for k in range(3))
    return (r > 150) & (r - b > 90) & (g > 0.45 * r) & (g < 0.85 * r)


def test_a_show_recording_frames_the_robot(tmp_path):
    html = tmp_path / "show.html"
    command = [sys.executable, "-m", "diagrams.cli", "show", "--duration", "0.2", "--record", str(html)]
    r = subprocess.run(command, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rgb = screenshot(html, tmp_path / "show.png", tmp_path)
    mask = plates(rgb)
    ys, xs = np.nonzero(mask)
    assert mask.mean() > 0.005  # Meshcat's default view shows the robot a few pixels high
    assert (ys.max() - ys.min()) > 0.4 * rgb.shape[0]  # the robot spans a good part of the view's height
    assert abs(xs.mean() - rgb.shape[1] / 2) < 0.25 * rgb.shape[1]  # and stands near the middle


def test_a_heart_recording_shows_the_robot_and_the_screen(tmp_path):
    scenario = "{heart_duration: 7.0, first_points: 2, approach_time: 0.3, calibration_offsets: [-0.01, 0.01], calibration_settle: 0.3}"  # noqa: E501
    r = subprocess.run(
        [sys.executable, "-m", "diagrams.cli", "heart", "--points", "42", "--runs", "1", "--jobs", "1",
         "--meshcat", "--out", str(tmp_path), "--scenario-text", scenario],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    rgb = screenshot(tmp_path / "heart_42_run1.html", tmp_path / "heart.png", tmp_path)
    ys, _ = np.nonzero(plates(rgb))
    assert len(ys) > 0.003 * rgb.shape[0] * rgb.shape[1]
    assert (ys.max() - ys.min()) > 0.3 * rgb.shape[0]
