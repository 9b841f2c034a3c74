"""``ckm hardware check``: a sane robot passes every line (both emulator devices, each slider moved); a
lossy link and a camera without depth fail, each line saying what to look at."""

import json
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest


def ckm(*args, timeout=180):
    return subprocess.run(
        [sys.executable, "-m", "diagrams.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize("device", ["python", "firmware"])
def test_a_sane_robot_passes_every_check(device, tmp_path):
    r = ckm(
        "hardware", "check", "--port", "emulator", "--device", device, "--move", "--out", tmp_path, "--json"
    )
    assert r.returncode == 0, r.stdout + r.stderr
    out = json.loads(r.stdout)
    names = [c["name"] for c in out["checks"]]
    assert out["ok"] and all(c["ok"] for c in out["checks"])
    assert names[:5] == ["status rate", "frames", "command round trip", "faults", "homed"]
    assert sum(name.startswith("slider ") for name in names) == 9  # each one out and back
    log = (tmp_path / "teensy.log").read_text()
    assert log.rfind("DISABLE") > log.rfind(" tx SETPOINT ")  # disabled after the moves


def test_a_lossy_link_fails_with_what_to_look_at(tmp_path):
    link = tmp_path / "teensy"
    emulator = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "emulate-teensy", "--link", link, "--corrupt", "0.3",
         "--duration", "60"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert emulator.stdout.readline().strip() == str(link)
        r = ckm("hardware", "check", "--port", link, "--out", tmp_path / "out", "--json")
    finally:
        emulator.terminate()
        emulator.wait(10)
    assert r.returncode == 1, r.stderr
    failed = {c["name"]: c for c in json.loads(r.stdout)["checks"] if not c["ok"]}
    assert "frames" in failed and "cable" in failed["frames"]["look_at"]
    assert "status rate" in failed  # a third of the status frames lost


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
