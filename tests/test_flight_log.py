"""The flight recorder: the file's round trip, a killed writer's file, a logged plug trial replayed to the
very commands it holds, a changed field that parts the runs, a log as the hardware's camera, bad logs."""

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from ckm_drake import flight_log
from ckm_drake.flight_log.reader import FlightLog, LogError, decode_image
from ckm_drake.flight_log.writer import FlightLogWriter
from diagrams.experiments.plug.scenario import load_scenario


def ckm(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "diagrams.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_round_trip_is_exact_and_uses_foxglove_schemas(tmp_path):
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    step = np.float32(1e-3)  # a D435i's z16 unit: depths that are whole millimetres, as the sensor gives
    depth = np.rint(rng.uniform(0.1, 3.0, (48, 64)).astype(np.float32) / step) * step
    depth[0, :5] = 0.0  # no depth there
    values = rng.standard_normal(9) * np.logspace(-12, 3, 9)
    path = tmp_path / "a.mcap"
    with FlightLogWriter(path) as w:
        w.attach("scenario.yaml", "application/yaml", "gain: 1.5\n")
        w.metadata(flight_log.RUN, {"experiment": "plug", "seed": 7, "case": {"task": "unplug"}})
        w.json("/x", 1 / 3, {"v": values, "nan": math.nan, "inf": math.inf, "ninf": -math.inf, "ok": True})
        assert w.frame(0.1, 0.0666, rgb, depth, "C")
        w.calibration(
            flight_log.CALIBRATION, 0.1, 0.0666, [[300, 0, 31.5], [0, 301, 23.5], [0, 0, 1]], 64, 48, "C"
        )
        w.transform("/robot/X_WT", 0.1, "W", "T", [0.1, 0.2, 0.3], [np.cos(0.3), 0.0, 0.0, np.sin(0.3)])
        w.annotations(flight_log.ANNOTATIONS, 0.1, 0.0666, boxes=[(1, 2, 30, 40, (1, 0, 0, 1))],
                      circles=[(10, 11, 8, (0, 1, 0, 1))], texts=[(5, 5, "plug 0.91")])  # fmt: skip
    log = FlightLog(path)
    assert not log.truncated
    assert log.run == {"experiment": "plug", "seed": 7, "case": {"task": "unplug"}}
    assert log.attachments["scenario.yaml"] == b"gain: 1.5\n"
    (m,) = log.json("/x")
    assert m["t"] == 1 / 3 and np.array_equal(m["v"], values) and m["ok"] is True
    assert math.isnan(m["nan"]) and m["inf"] == math.inf and m["ninf"] == -math.inf
    assert np.array_equal(decode_image(log.messages(flight_log.COLOUR)[0]), rgb)
    mm = decode_image(log.messages(flight_log.DEPTH)[0])
    assert mm.dtype == np.uint16 and np.array_equal(mm.astype(np.float32) * step, depth)
    calibration = log.messages(flight_log.CALIBRATION)[0]
    assert list(calibration.K) == [300, 0, 31.5, 0, 301, 23.5, 0, 0, 1] and calibration.width == 64
    X = log.messages("/robot/X_WT")[0]
    assert (X.parent_frame_id, X.child_frame_id, X.translation.z) == ("W", "T", 0.3)
    assert X.rotation.w == pytest.approx(np.cos(0.3)) and X.rotation.z == pytest.approx(np.sin(0.3))
    annotations = log.messages(flight_log.ANNOTATIONS)[0]
    assert len(annotations.points[0].points) == 4 and annotations.texts[0].text == "plug 0.91"
    assert annotations.circles[0].position.x == 10
    # and the mcap package's own reader, with the file's summary, sees Foxglove's schemas
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    assert schemas[flight_log.COLOUR].name == "foxglove.CompressedImage"
    assert schemas[flight_log.CALIBRATION].name == "foxglove.CameraCalibration"
    assert schemas[flight_log.ANNOTATIONS].name == "foxglove.ImageAnnotations"
    assert schemas["/robot/X_WT"].name == "foxglove.FrameTransform"
    assert schemas["/x"].encoding == "jsonschema"


@pytest.mark.parametrize(
    "shape, dtype", [((48, 64, 3), np.uint8), ((1, 1, 3), np.uint8), ((37, 53), np.uint16)]
)
def test_png_encoder_round_trips_through_opencv(shape, dtype):
    """The flight log's own PNG encoder (sub filter, ISA-L deflate) gives files any PNG reader reads back
    exactly: random pixels, both byte orders' halves of 16-bit values, one-pixel images."""
    from ckm_drake.flight_log.png import encode

    pixels = np.random.default_rng(11).integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype)
    back = cv2.imdecode(np.frombuffer(encode(pixels), np.uint8), cv2.IMREAD_UNCHANGED)
    back = cv2.cvtColor(back, cv2.COLOR_BGR2RGB) if back.ndim == 3 else back
    assert back.dtype == dtype and np.array_equal(back, pixels)
    with pytest.raises(ValueError, match="allowed"):
        encode(pixels.astype(np.float32))


def test_on_the_wall_clock_a_frame_the_encoder_cannot_take_is_dropped_not_waited_for(tmp_path):
    """A run on the robot must never wait on its log: with the encoder ``max_images`` behind, a frame is
    dropped and counted (a simulated run waits instead, and keeps every frame)."""
    rgb = np.random.default_rng(2).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    depth = np.full((480, 640), 0.5, np.float32)
    for wait in (False, True):
        path = tmp_path / f"wait_{wait}.mcap"
        with FlightLogWriter(path, max_images=2, wait_for_images=wait) as w:
            w.metadata(flight_log.RUN, {"experiment": "plug"})
            logged = [w.frame(k / 30, k / 30, rgb, depth, "C") for k in range(20)]
        log = FlightLog(path)
        assert log.count(flight_log.COLOUR) == log.count(flight_log.DEPTH) == sum(logged)
        assert w.dropped_frames == logged.count(False)
        if wait:
            assert all(logged)
        else:
            assert logged[0] and not all(logged)  # noisy 640 x 480 frames, far faster than they encode


def _camera_log(path, frames, stamps, *, noise=None, crc=None):
    """A log of these RGB frames taken at ``stamps``, logged a frame later, with a depth each; with ``noise``
    (a ColourNoise) the frames are logged before it, as a simulated camera's."""
    with FlightLogWriter(path) as w:
        w.metadata(flight_log.RUN, {"experiment": "plug"})
        if noise is not None:
            w.metadata(
                flight_log.CAMERA, {"colour": "rendered", "noise_std": noise.std, "noise_seed": noise.seed}
            )
        for k, (rgb, stamp) in enumerate(zip(frames, stamps, strict=True)):
            t = stamp + 1 / 30
            assert w.frame(t, stamp, rgb, np.full(rgb.shape[:2], 0.25 + 0.001 * k), "C")
            seen = noise.apply(rgb, stamp) if noise is not None else rgb
            w.json(
                flight_log.FRAME, t, {"image_time": stamp, "colour": True, "crc32": crc or zlib.crc32(seen)}
            )


def test_a_log_camera_plays_on_the_diagram_clock(tmp_path):
    """``LogCamera.frame_at(t)``: the newest frame taken at or before t, with its depth in metres, whatever
    the wall clock; a ``CameraSource`` on it stamps the frames with the times they were taken."""
    from pydrake.systems.analysis import Simulator

    from hardware_interface.cameras import LogCamera
    from systems.camera_source import CameraSource

    rng = np.random.default_rng(5)
    frames = [rng.integers(0, 256, (24, 32, 3), dtype=np.uint8) for _ in range(4)]
    stamps = [3.0 + k / 30 for k in range(4)]
    _camera_log(tmp_path / "cam.mcap", frames, stamps)
    cam = LogCamera(tmp_path / "cam.mcap").start()
    assert cam.clocked and cam.has_depth and cam.frame_at(2.99) is None and cam.status == "ok"
    frame = cam.frame_at(stamps[2] + 0.01)
    assert frame.stamp == stamps[2] and frame.sequence == 3 and np.array_equal(frame.rgb, frames[2])
    assert np.allclose(frame.depth, 0.252) and frame.depth.dtype == np.float32
    assert cam.frame_at(stamps[2] + 0.02) is frame  # decoded once
    source = CameraSource(cam, period=1 / 30)
    simulator = Simulator(source)
    seen = {}
    for k in range(1, 4):
        simulator.AdvanceTo(stamps[k] + 1e-3)  # its update at the frame's instant took it
        context = simulator.get_context()
        rgb = source.GetOutputPort("rgb_image").Eval(context).data[:, :, :3]
        seen[float(source.GetOutputPort("image_time").Eval(context)[0])] = rgb.copy()
    assert list(seen) == stamps[1:] and all(
        np.array_equal(seen[t], frames[k + 1]) for k, t in enumerate(seen)
    )
    simulator.AdvanceTo(stamps[-1] + 0.2)
    assert cam.status == "ended"
    cam.stop()


def test_a_simulated_camera_is_logged_before_its_noise_and_played_with_it(tmp_path):
    """A simulated camera's colour is logged as rendered, with the noise's seed: a log's frames give the
    very pixels the run saw (their CRC-32 checked), and another noise is refused in one line."""
    from ckm_drake.image_noise import ColourNoise
    from hardware_interface.cameras import CameraError, LogCamera

    rendered = [np.full((24, 32, 3), 90 + 10 * k, np.uint8) for k in range(3)]
    stamps = [0.5 + k / 30 for k in range(3)]
    noise = ColourNoise(2.0, seed=4)
    _camera_log(tmp_path / "sim.mcap", rendered, stamps, noise=noise)
    frames = FlightLog(tmp_path / "sim.mcap").frames()
    for frame, image, stamp in zip(frames, rendered, stamps, strict=True):
        rgb, depth = frame.load()
        assert frame.image_time == stamp and np.array_equal(rgb, ColourNoise(2.0, seed=4).apply(image, stamp))
        assert 1.5 < np.std(rgb.astype(float) - image) < 2.5  # the noise is there: 2 levels
    assert np.array_equal(
        LogCamera(tmp_path / "sim.mcap").start().frame_at(stamps[1]).rgb, frames[1].load()[0]
    )
    _camera_log(tmp_path / "other.mcap", rendered, stamps, noise=noise, crc=12345)
    with pytest.raises(LogError, match="does not give the pixels the run saw"):
        FlightLog(tmp_path / "other.mcap").frames()[0].load()
    with pytest.raises(CameraError, match="CRC-32"):
        LogCamera(tmp_path / "other.mcap").start().frame_at(stamps[0])


KILLED_WRITER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from ckm_drake.flight_log.writer import FlightLogWriter
    w = FlightLogWriter(sys.argv[1])
    w.metadata("run", {"experiment": "plug"})
    rgb = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    print("started", flush=True)
    k = 0
    while True:
        w.json("/wall", k * 0.01, {"wall": time.time()})
        if k % 3 == 0:
            w.frame(k * 0.01, k * 0.01, rgb, None, "C")
        k += 1
        time.sleep(0.01)
    """
)


def test_a_killed_writer_loses_at_most_the_last_second(tmp_path):
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, str(path)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "started"
    time.sleep(3.5)
    killed_at = time.time()
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    log = FlightLog(path)
    assert log.truncated  # no summary: the writer never closed it
    walls = [m["wall"] for m in log.json("/wall")]
    assert walls == sorted(walls) and len(walls) > 100
    assert killed_at - walls[-1] <= 1.0 + 0.3  # the flush period, and the scheduling of a loaded machine
    assert log.count("/camera0/color") >= len(walls) // 3 - 1


def layout_topics() -> set[str]:
    """The topics that docs/foxglove/plug.json's panels read."""
    found = set()

    def walk(node):
        if isinstance(node, dict):
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
        elif isinstance(node, str) and node.startswith("/"):
            found.add(node.split(".")[0])

    walk(json.loads((Path(__file__).parents[1] / "docs" / "foxglove" / "plug.json").read_text()))
    return found


def _topics_and_schemas(path):
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}


SETTLE = 1.0
"""The logged trial's settle [s] (3 by default; shorter, so the tests run sooner)."""


@pytest.fixture(scope="module")
def logged_unplug(tmp_path_factory):
    """One simulated unplug trial with its flight log (the trial is a full one: about a minute)."""
    out = tmp_path_factory.mktemp("logged")
    r = ckm(
        "plug",
        "--task",
        "unplug",
        "--trials",
        "1",
        "--seed",
        "1",
        "--log",
        "--jobs",
        "1",
        "--out",
        out,
        "--json",
    )
    assert r.returncode == 0, r.stderr
    trial = json.loads(r.stdout)["results"]["unplug"]["trials_run"][0]
    return out / "unplug_trial1.mcap", trial


def test_a_plug_trial_log_has_the_channels_and_attachments(logged_unplug):
    path, trial = logged_unplug
    assert trial["log"] == str(path)
    schemas = _topics_and_schemas(path)
    for topic, schema in {
        flight_log.COLOUR: "foxglove.CompressedImage", flight_log.DEPTH: "foxglove.CompressedImage",
        flight_log.CALIBRATION: "foxglove.CameraCalibration",
        flight_log.ANNOTATIONS: "foxglove.ImageAnnotations",
        "/robot/X_WT": "foxglove.FrameTransform", "/truth/X_WT": "foxglove.FrameTransform",
    }.items():  # fmt: skip
        assert schemas[topic] == schema, topic
    log = FlightLog(path)
    needed = {flight_log.SLIDER_STATUS, flight_log.SLIDER_COMMAND, "/robot/valve", "/robot/estimated_bending",
              "/task/phase", "/task/feature_error", "/truth/grasp", "/truth/insertion_depth"}  # fmt: skip
    assert needed <= log.topics
    assert layout_topics() <= log.topics  # the layout in docs/ shows what a log has
    run = log.run
    assert run["experiment"] == "plug" and run["case"] == {"task": "unplug"} and run["seed"] == 1
    assert len(run["model_sha256"]) == 64 and "plug" in run["command"] and run["version"]
    assert {"scenario.yaml", "robot.yaml"} <= set(log.attachments)
    # only the frames the run took: none while the camera rested (the settle)
    phases = log.json("/task/phase")
    first_detect = min(m["t"] for m in phases if m["phase"] >= 1)
    frames = [m for m in log.json("/camera0/frame") if not m.get("initial")]
    assert frames and min(m["image_time"] for m in frames) >= first_detect - 0.05
    assert len({m["image_time"] for m in frames}) == len(frames) == log.count(flight_log.COLOUR)
    # the valve logged is the one on the set-point frame: on while the jaws hold the plug at the end
    assert log.json("/robot/valve")[-1]["valve"] == 1.0 and trial["success"]


def test_replay_of_a_simulated_log_gives_the_very_commands(logged_unplug, tmp_path):
    path, _ = logged_unplug
    r = ckm("replay", path, "--out", tmp_path, "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["max_command_difference"] == 0.0 and out["first_divergence_time_s"] is None
    assert out["frames"] > 100 and out["commands_compared"] > 1000 and not out["model_changed"]
    assert json.loads((tmp_path / "replay.json").read_text()) == out
    replayed = FlightLog(tmp_path / "replay.mcap")
    assert replayed.json("/task/phase")[-1]["phase"] == FlightLog(path).json("/task/phase")[-1]["phase"]


HEART = (
    "{heart_duration: 12.0, first_points: 4, approach_time: 1.0, calibration_offsets: [-0.01, 0.01],"
    " calibration_settle: 0.6}"
)


def test_a_heart_run_logs_and_replays_to_the_very_commands(tmp_path):
    """The eye-to-hand experiment logs through the same recorder: the fixed camera's frames with the laser
    dot drawn on them, the calibration in the run record; its replay computes the very set-points."""
    r = ckm("heart", "--points", "42", "--runs", "1", "--jobs", "1", "--log", "--out", tmp_path,
            "--scenario-text", HEART, "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)["results"]["42"]["runs"][0]
    path = tmp_path / "heart_42_run1.mcap"
    assert run["log"] == str(path)
    log = FlightLog(path)
    assert log.run["experiment"] == "heart" and log.run["case"] == {"points": 42}
    assert np.asarray(log.run["image_map"]["R"]).shape == (2, 2)
    assert log.count(flight_log.COLOUR) >= run["frames"] > 20  # the approach's frames too
    assert flight_log.DEPTH not in log.topics and {"/truth/dot_pixel", "/task/features"} <= log.topics
    rings = [a.circles for a in log.messages(flight_log.ANNOTATIONS) if a.circles]
    assert len(rings) > 30  # the dot, found
    r = ckm("replay", path, "--out", tmp_path / "replay", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["experiment"] == "heart" and out["frames"] > 30 and out["commands_compared"] > 150
    assert out["max_command_difference"] == 0.0 and out["first_divergence_time_s"] is None


def test_a_replay_ended_by_sigterm_writes_what_it_replayed(logged_unplug, tmp_path):
    path, _ = logged_unplug
    proc = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "replay", str(path), "--out", str(tmp_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    replayed = tmp_path / "replay.mcap"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (replayed.is_file() and replayed.stat().st_size > 20_000):
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    out = json.loads((tmp_path / "replay.json").read_text())
    assert out["status"] == "stopped" and out["commands_compared"] > 10
    assert out["max_command_difference"] == 0.0  # as far as it got, the very commands


def test_replay_with_a_changed_field_shows_where_the_runs_part(logged_unplug, tmp_path):
    path, _ = logged_unplug
    r = ckm("replay", path, "--out", tmp_path, "--json", "--scenario-text", "gain: 0.8")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["max_command_difference"] > 1e-4
    assert out["first_divergence_time_s"] > SETTLE  # the gain acts from the align on: the settle is alike
    rows = np.genfromtxt(tmp_path / "commands.csv", delimiter=",", names=True)
    before = rows["t_s"] < out["first_divergence_time_s"]
    assert before.any() and np.all(rows["diff_m"][before] == 0) and rows["diff_m"][~before][0] > 0


def _phase_starts(log) -> dict[int, float]:
    starts = {}
    for m in log.json("/task/phase"):
        starts.setdefault(int(m["phase"]), m["t"])
    return starts


def test_a_log_is_the_hardware_camera_for_a_dry_run(logged_unplug, tmp_path):
    """The eye-in-hand hardware path end to end against the emulator, with the log's colour and depth as its
    camera (played on the diagram's clock): detect, align on the depth, the stroke, the grip with the valve
    on the set-point frames, the retreat; logged; disabled at the end."""
    path, _ = logged_unplug
    r = ckm("plug", "--hardware", "--port", "emulator", "--camera", path, "--task", "unplug", "--trials", "1",
            "--out", tmp_path, "--json", timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    trial = payload["results"]["unplug"]["trials_run"][0]
    assert trial["success"] is False and trial["reason"] == "not measured on the robot"
    # the camera's own intrinsics (the log's calibration) replace the scenario's
    assert payload["camera_intrinsics"]["source"] == "log"
    assert payload["camera_intrinsics"]["fx"] == FlightLog(path).messages(flight_log.CALIBRATION)[0].K[0]
    assert trial["phase_reached"] == "done"
    dry = FlightLog(tmp_path / "unplug_trial1.mcap")  # on by default on the hardware
    logged, starts = _phase_starts(FlightLog(path)), _phase_starts(dry)
    assert set(starts) >= {1, 2, 3, 4, 5, 6}  # detect, align, stroke, grip, retreat, done
    # the logged frames arrive when they were taken: the align ends on the frame the logged run's did
    assert starts[3] == pytest.approx(logged[3], abs=0.1)
    assert dry.run["clock"] == "wall" and dry.count(flight_log.DEPTH) > 10
    assert any(len(a.points) for a in dry.messages(flight_log.ANNOTATIONS))  # YOLO found the plug
    assert dry.count("/hardware/link_ok") > 0 and "/truth/X_WT" not in dry.topics
    log = (tmp_path / "teensy.log").read_text()
    setpoints = [line for line in log.splitlines() if " tx SETPOINT " in line]
    valves = [line.rsplit(" ", 1)[1] for line in setpoints]
    # unplug: the jaws close once, at the grip, on the set-point frames, and hold to the end
    closes = valves.index("True")
    assert "False" not in valves[closes:] and "True" not in valves[:closes]
    period = 1.0 / load_scenario().control_rate
    assert closes * period == pytest.approx(starts[4], abs=0.03)  # one a control period from 0
    assert len(setpoints) > 100 and log.rfind("DISABLE") > log.rfind("SETPOINT")  # disabled at the end


def test_a_killed_run_leaves_a_log_that_opens(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "plug", "--task", "unplug", "--trials", "1", "--log",
         "--jobs", "1", "--out", str(tmp_path), "--scenario-text", "settle: 0.3"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    path = tmp_path / "unplug_trial1.mcap"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (path.is_file() and path.stat().st_size > 4e6):
        time.sleep(0.5)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    log = FlightLog(path)
    assert log.truncated and log.count(flight_log.COLOUR) > 0 and log.count(flight_log.SLIDER_STATUS) > 0
    assert log.run["experiment"] == "plug"


def _log_with(path, run, topics=()):
    with FlightLogWriter(path) as w:
        w.attach("scenario.yaml", "application/yaml", "{}\n")
        w.metadata(flight_log.RUN, run)
        for topic in topics:
            w.json(topic, 0.0, {"positions_m": [0.0] * 9, "setpoints_m": [0.0] * 9, "image_time": -1.0})
    return path


PLUG_RUN = {"experiment": "plug", "case": {"task": "unplug"}, "seed": 1, "clock": "simulated",
            "status_period": 0.002, "camera_period": 1 / 30, "control_period": 0.01}  # fmt: skip


@pytest.mark.parametrize("kind", ["missing", "truncated", "not_mcap", "other_experiment", "no_topics"])
def test_bad_logs_are_refused_in_one_line(kind, tmp_path):
    path = tmp_path / "bad.mcap"
    if kind == "truncated":
        good = _log_with(tmp_path / "good.mcap", PLUG_RUN)
        path.write_bytes(good.read_bytes()[:40])
    elif kind == "not_mcap":
        path.write_text("t,x\n0,1\n")
    elif kind == "other_experiment":
        _log_with(path, PLUG_RUN | {"experiment": "velocity"})  # it has no replay
    elif kind == "no_topics":
        _log_with(path, PLUG_RUN, [flight_log.SLIDER_COMMAND])
    r = ckm("replay", path, "--out", tmp_path / "out")
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and str(path) in r.stderr
    word = {"missing": "no such file", "truncated": "truncated", "not_mcap": "not an MCAP file",
            "other_experiment": "'velocity'", "no_topics": flight_log.SLIDER_STATUS}[kind]  # fmt: skip
    assert word in r.stderr
    assert not (tmp_path / "out" / "replay.json").exists()
    with (
        pytest.raises(LogError) if kind in ("missing", "truncated", "not_mcap") else contextlib.nullcontext()
    ):
        FlightLog(path)


def test_a_bad_log_as_camera_is_refused_before_the_robot_is_enabled(tmp_path):
    bad = _log_with(tmp_path / "nocamera.mcap", PLUG_RUN, [flight_log.SLIDER_COMMAND])
    r = ckm(
        "plug", "--hardware", "--port", "emulator", "--camera", bad, "--trials", "1", "--out", tmp_path / "o"
    )
    assert r.returncode == 2 and "without camera frames" in r.stderr, r.stderr
    assert not (tmp_path / "o" / "teensy.log").exists()
