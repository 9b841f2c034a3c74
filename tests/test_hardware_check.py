"""``ckm hardware check``: a sane robot passes every line (both emulator devices, each slider moved); a
lossy link and a camera without depth fail, each line saying what to look at."""

import json
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
from conftest import teensy_emulator


def ckm(*args, timeout=180):
    return subprocess.run(
        [sys.executable, "-m", "diagrams.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize("device", ["python", "firmware"])
def test_a_sane_robot_passes_every_check(device, tmp_path):
    parked = ["--parked"] if device == "firmware" else []  # the homing itself: tested on both elsewhere
    r = ckm(
        "hardware", "check", "--port", "emulator", "--device", device, "--move", *parked, "--out", tmp_path,
        "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    out = json.loads(r.stdout)
    names = [c["name"] for c in out["checks"]]
    assert out["ok"] and all(c["ok"] for c in out["checks"])
    assert names[:6] == ["status rate", "frames", "command round trip", "faults", "end-stops", "homed"]
    assert sum(name.startswith("slider ") for name in names) == 9  # each one out and back
    log = (tmp_path / "teensy.log").read_text()
    assert log.rfind("DISABLE") > log.rfind(" tx SETPOINT ")  # disabled after the moves


def test_a_lossy_link_fails_with_what_to_look_at(tmp_path):
    link = tmp_path / "teensy"
    with teensy_emulator(link, "--corrupt", "0.3"):
        r = ckm("hardware", "check", "--port", link, "--out", tmp_path / "out", "--json")
    assert r.returncode == 1, r.stderr
    failed = {c["name"]: c for c in json.loads(r.stdout)["checks"] if not c["ok"]}
    assert "frames" in failed and "cable" in failed["frames"]["look_at"]
    assert "status rate" in failed  # a third of the status frames lost


def test_a_dead_end_stop_fails_the_homing_line_naming_its_slider(tmp_path):
    """With --move the check homes the tables on their switches: a switch that never closes fails that line,
    names its slider and where to look, and nothing is moved after it."""
    link = tmp_path / "teensy"
    with teensy_emulator(link, "--dead-switch", "3"):
        r = ckm("hardware", "check", "--port", link, "--move", "--out", tmp_path / "out", "--json")
    assert r.returncode == 1, r.stderr
    checks = {c["name"]: c for c in json.loads(r.stdout)["checks"]}
    assert checks["end-stops"]["ok"] and not checks["homed"]["ok"]
    homed = checks["homed"]
    assert "slider 3" in homed["value"] and "slider 3's end-stop switch" in homed["look_at"]
    assert not any(name.startswith("slider ") for name in checks)  # no move after a failed homing
    assert " tx SETPOINT " not in (tmp_path / "out" / "teensy.log").read_text()


def test_a_camera_without_depth_fails_that_line(tmp_path):
    video = tmp_path / "camera.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (160, 120))
    for k in range(150):
        writer.write(np.full((120, 160, 3), k % 255, np.uint8))
    writer.release()
    start = time.monotonic()
    r = ckm("hardware", "check", "--port", "emulator", "--camera", video, "--out", tmp_path, "--json")
    assert r.returncode == 1 and time.monotonic() - start < 120, r.stderr
    checks = {c["name"]: c for c in json.loads(r.stdout)["checks"]}
    assert checks["camera rate"]["ok"]  # the file plays at its own 30 fps
    assert not checks["camera depth"]["ok"] and "realsense" in checks["camera depth"]["look_at"]
    r = ckm("hardware", "check", "--port", "emulator", "--camera", video, "--out", tmp_path)
    assert "FAIL camera depth" in r.stdout and "look at" in r.stdout


def test_bad_inputs_are_refused_before_anything_starts(tmp_path):
    for args, word in ((["--port", tmp_path / "none"], "no such device"),
                       (["--port", "emulator", "--camera", tmp_path / "x.mcap"], "--camera")):  # fmt: skip
        r = ckm("hardware", "check", *args, "--out", tmp_path)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and word in r.stderr, r.stderr
