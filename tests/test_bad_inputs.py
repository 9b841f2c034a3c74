"""Every subcommand refuses bad input before any work starts: exit 2, one line naming the option or field,
the bad value and the allowed range; never a traceback; nothing written, nothing an earlier run left lost."""

import json

import pytest

SHORT = "{heart_duration: 7.0, first_points: 2, approach_time: 0.2, calibration_settle: 0.2}"
Q = "0,3,0.17,1.57,2,0.17,1.57,1,0.17"


def robot_yaml(tmp_path, text):
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return path


BAD = [
    # (argv, what the one line must say)
    (["fk", "--q", "0,1,2"], "--q: expected 9 comma-separated numbers; got 3"),
    (["fk", "--q", "nan,3,0.17,1.57,2,0.17,1.57,1,0.17"], "--q nan,3"),
    (["fk", "--q", "0,inf,0.17,1.57,2,0.17,1.57,1,0.17"], "finite numbers"),
    (["fk", "--q", "0,9.3,0.17,0,0,0.17,0,0,0.17"], "bending angle"),
    (["fk", "--q", "0,-3,0.17,0,0,0.17,0,0,0.17"], "kappa must be >= 0"),
    (["fk"], "the following arguments are required: --q"),
    (["ik", "--target", "1,1,0"], "no configuration inside the limits"),
    (["ik", "--target", "nan,0,0.6"], "finite numbers"),
    (["ik", "--target", "0.1,0,0.6", "--axis", "0,0,0"], "--axis 0,0,0: allowed: a non-zero direction"),
    (["cables", "--q", "a,b"], "--q 'a,b': expected 9"),
    (["velocity", "--dt", "0"], "argument --dt: 0; allowed: 1e-05 to 0.1 s"),
    (["velocity", "--dt", "-1"], "argument --dt: -1; allowed: 1e-05 to 0.1 s"),
    (["velocity", "--dt", "nan"], "argument --dt: nan; allowed: a finite number"),
    (["velocity", "--duration", "inf"], "argument --duration: inf; allowed: a finite number"),
    (
        ["velocity", "--dt", "0.09", "--duration", "0.04"],
        "dt = 0.09; allowed: shorter than duration (0.04 s)",
    ),
    (["velocity", "--duration", "1000"], "argument --duration: 1000; allowed: 0.001 to 60 s"),
    (["velocity", "--out", "/dev/null"], "--out /dev/null: exists and is not a folder"),
    (["show", "--duration", "-1"], "argument --duration: -1; allowed: > 0"),
    (["show", "--duration", "nan"], "argument --duration: nan; allowed: a finite number"),
    (["show", "--port", "80"], "argument --port: 80; allowed: 1024-65535"),
    (["show", "--port", "70000"], "argument --port: 70000; allowed: 1024-65535"),
    (["show", "--port", "abc"], "'abc' is not an integer; allowed: 1024-65535"),
    (["show", "--mode", "floppy"], "argument --mode: invalid choice: 'floppy'"),
    (["show", "--record", "/"], "--record /: is a folder"),
    (
        ["show", "--record", "/dev/null/x.html"],
        "--record /dev/null/x.html: its folder /dev/null: exists and is not",
    ),
    (["plug", "--task", "dance"], "argument --task: invalid choice: 'dance'"),
    (["plug", "--hardware"], "--hardware needs --port PATH"),
    (["plug", "--port", "emulator"], "--port and --camera go with --hardware"),
    (["plug", "--trials", "0"], "argument --trials: 0; allowed: 1-1000"),
    (["plug", "--jobs", "0"], "argument --jobs: 0; allowed: 1-64"),
    (["plug", "--model", "/no/model.onnx"], "--model /no/model.onnx: no such file"),
    (
        ["plug", "--scenario-text", "{retention_force: -1}"],
        "retention_force = -1.0",
    ),
    (
        ["plug", "--scenario-text", "{gripper: {pad_stiffness: -1}}"],
        "gripper.pad_stiffness = -1.0",
    ),
    (
        ["plug", "--scenario-text", "{socket: {contact_depth: 0.02}}"],
        "socket.contact_depth = 0.02",
    ),
    (
        ["plug", "--scenario-text", "{socket_xyz: [5, 0, 0.5]}"],
        "socket_xyz x = 5.0",
    ),
    (
        ["plug", "--scenario-text", "{camera: {depth: false}}"],
        "camera.depth = false",
    ),
    (["plug", "--scenario-text", "{gripper: {delay: 9}}"], "gripper.delay = 9.0"),
    (
        ["plug", "--scenario-text", "{approach_speed: 0.5}"],
        "approach_speed = 0.5; allowed: 0 to 0.1 m/s (0: stroke_speed)",
    ),
    (
        ["plug", "--scenario-text", "{slow_standoff: 0}"],
        "slow_standoff = 0.0; allowed: 0.005 to 0.2 m",
    ),
    (
        ["plug", "--scenario-text", "{camera: {fx: abc}}"],
        "--scenario-text: camera.fx: could not convert string to float: 'abc'",
    ),
    (["plug", "--scenario-text", "{socket: {clearance: .nan}}"], "nan"),
    (
        ["plug", "--scenario-text", "{socket: {blade_chamfer: 0.001}}"],
        "socket.blade_chamfer = 0.001",
    ),
    (["plug", "--scenario-text", "{standof: 1}"], "--scenario-text"),
    (
        ["plug", "--out", "/dev/null"],
        "--out /dev/null: exists and is not a folder",
    ),
    (["heart", "--points", "50"], "--points 50; allowed: 42, 82, 162, 322"),
    (["heart", "--points", "abc"], "--points 'abc'; allowed: 42, 82, 162, 322"),
    (["heart", "--points", "42,42"], "--points 42,42: each point count once"),
    (["heart", "--runs", "0"], "argument --runs: 0; allowed: 1-1000"),
    (["heart", "--runs", "-3"], "argument --runs: -3; allowed: 1-1000"),
    (["heart", "--runs", "2.5"], "argument --runs: '2.5' is not an integer"),
    (["heart", "--seed", "-1"], "argument --seed: -1; allowed: 0-"),
    (["heart", "--jobs", "0"], "argument --jobs: 0; allowed: 1-64"),
    (["heart", "--jobs", "1000"], "argument --jobs: 1000; allowed: 1-64"),
    (["heart", "--scenario", "/no/such.yaml"], "--scenario /no/such.yaml: no such file"),
    (["heart", "--scenario-text", "{gain: -1}"], "gain = -1.0; allowed: 0.001 to 30 1/s"),
    (["heart", "--scenario-text", "{gain: 0}"], "gain = 0.0; allowed: 0.001 to 30 1/s"),
    (["heart", "--scenario-text", "{gain: .nan}"], "gain = nan; allowed: a finite number"),
    (
        ["heart", "--scenario-text", "{heart_duration: .inf}"],
        "heart_duration = inf; allowed: 0.1 to 600 s",
    ),
    (
        ["heart", "--scenario-text", "{heart_duration: 0.001}"],
        "heart_duration = 0.001; allowed: 0.1 to 600 s",
    ),
    (
        ["heart", "--scenario-text", "{approach_time: -1}"],
        "approach_time = -1.0; allowed: 0 to 60 s",
    ),
    (["heart", "--scenario-text", "{camera: {fps: 0}}"], "camera.fps = 0.0; allowed: 1 to 240 Hz"),
    (["heart", "--scenario-text", "{camera: {noise_std: -1}}"], "camera.noise_std = -1.0; allowed"),
    (["heart", "--scenario-text", "{camera: {width: 0}}"], "camera.width = 0; allowed: 16 to 1920 px"),
    (
        ["heart", "--scenario-text", "{camera: {near: 1, far: 0.5}}"],
        "near = 1.0, far = 0.5; allowed: near < far",
    ),
    (
        ["heart", "--scenario-text", "{plant: {time_step: 0}}"],
        "plant.time_step = 0.0; allowed: 0.0001 to 0.01 s",
    ),
    (
        ["heart", "--scenario-text", "{plant: {time_step: 20}}"],
        "plant.time_step = 20.0; allowed: 0.0001 to 0.01",
    ),
    (
        ["heart", "--scenario-text", "{plant: {mode: kinematic}}"],
        "plant.mode = 'kinematic'; allowed: 'tendon'",
    ),
    (
        ["heart", "--scenario-text", "{robot: {physical: {spring_rate: -5}}}"],
        "robot.physical.spring_rate = -5.0; allowed",
    ),
    (["heart", "--scenario-text", "{control_rate: 5000}"], "control_rate = 5000.0 Hz; allowed: 1 Hz up to"),
    (["heart", "--scenario-text", "{servo_rate: 0}"], "servo_rate = 0.0 Hz; allowed: 1 Hz up to"),
    (
        ["heart", "--scenario-text", "{controller: pid}"],
        "controller = 'pid'; allowed: 'planar_map', 'laser_ray'",
    ),
    (["heart", "--scenario-text", "{reference: spline}"], "reference = 'spline'; allowed: 'path', 'points'"),
    (
        ["heart", "--scenario-text", "{calibration_offsets: [0.0]}"],
        "calibration_offsets = [0.0]; allowed: 2 to 7",
    ),
    (["heart", "--scenario-text", "{first_points: -2}"], "first_points = -2; allowed: 0 to 322"),
    (["heart", "--scenario-text", "{no_such_field: 1}"], "--scenario-text:"),
    (["heart", "--scenario-text", "{gain: fast}"], "--scenario-text:"),
    (["heart", "--scenario-text", "[1, 2"], "--scenario-text:"),
    (["heart", "--scenario-text", "{robot: {modules: []}}"], "RobotParams.modules: need at least one module"),
    (["heart", "--scenario-text", "{robot: {sliders: {travel: 0}}}"], "sliders.travel = 0.0; allowed"),
    (
        ["heart", "--scenario-text", "{robot: {sliders: {home_offsets: [0]}}}"],
        "sliders.home_offsets has 1 entries",
    ),
    (
        ["heart", "--scenario-text", "{robot: {tools: {laser: {xyz: [0, 0]}}}}"],
        "tools.laser.xyz has 2 entries",
    ),
    (
        ["heart", "--scenario-text", "{robot: {connector_lengths: [.nan, 0.09]}}"],
        "connector_lengths[0] = nan",
    ),
    (
        ["heart", "--scenario-text", "{station: {backend: moon}}"],
        "station.backend = 'moon'; allowed: 'simulated'",
    ),
    (["heart", "--scenario-text", "{station: {backend: robot}}"], "--port: missing"),
    (["heart", "--hardware"], "--hardware needs --port PATH (or 'emulator') and --camera SOURCE"),
    (
        ["heart", "--hardware", "--port", "/dev/no-such-tty", "--camera", "0"],
        "--port /dev/no-such-tty: no such",
    ),
    (
        ["heart", "--hardware", "--port", "/etc/hostname", "--camera", "0"],
        "--port /etc/hostname: not a serial",
    ),
    (
        ["heart", "--hardware", "--port", "emulator", "--camera", "/no/such.avi"],
        "--camera /no/such.avi: no such",
    ),
    (
        ["heart", "--hardware", "--port", "emulator", "--camera", "99"],
        "--camera 99: allowed device indices 0-63",
    ),
    (["heart", "--port", "emulator"], "--port and --camera go with --hardware"),
    (["heart", "--out", "/dev/null"], "--out /dev/null: exists and is not a folder"),
    (["heart", "--json", "/"], "--json /: is a folder"),
    (["heart", "--robot", "/no/such/robot.yaml"], "--robot /no/such/robot.yaml: no such file"),
    (["emulate-teensy", "--drop", "2"], "argument --drop: 2; allowed: 0 to 1 (a probability)"),
    (["emulate-teensy", "--corrupt", "-0.1"], "argument --corrupt: -0.1; allowed: 0 to 1 (a probability)"),
    (["emulate-teensy", "--delay", "-1"], "argument --delay: -1; allowed: 0 to 1 s"),
    (["emulate-teensy", "--duration", "0"], "argument --duration: 0; allowed: > 0"),
    (["emulate-teensy", "--unplug-at", "nan"], "argument --unplug-at: nan; allowed: a finite number"),
    (["emulate-teensy", "--parent-pid", "0"], "argument --parent-pid: 0; allowed: 1-"),
    (
        ["emulate-teensy", "--link", "/etc/hostname"],
        "--link /etc/hostname: exists and is not an emulator's link",
    ),
    (["demo", "--jobs", "0"], "argument --jobs: 0; allowed: 1-64"),
    (["demo", "--out", "/dev/null"], "--out /dev/null: exists and is not a folder"),
    (["velocity", "--dt", "1e-9"], "argument --dt: 1e-9; allowed: 1e-05 to 0.1 s"),
    (["heart", "--scenario-text", "{gain: 1e9}"], "gain = 1000000000.0; allowed: 0.001 to 30 1/s"),
    (["heart", "--scenario-text", "{posture_gain: -1}"], "posture_gain = -1.0; allowed: 0 to 100 1/s"),
    (
        ["heart", "--scenario-text", "{heart_duration: 1e9}"],
        "heart_duration = 1000000000.0; allowed: 0.1 to 600",
    ),
    (["heart", "--scenario-text", "{calibration_settle: 1e6}"], "calibration_settle = 1000000.0; allowed"),
    (
        ["heart", "--scenario-text", "{meshcat_publish_period: 1e-9}"],
        "meshcat_publish_period = 1e-09; allowed",
    ),
    (
        ["heart", "--scenario-text", "{slider_max_rate: 5}"],
        "slider_max_rate = 5.0; allowed: 0.0001 to 0.2 m/s",
    ),
    (["heart", "--scenario-text", "{laser_to_screen: 100}"], "laser_to_screen = 100.0; allowed: 0.01 to 1 m"),
    (["heart", "--scenario-text", "{camera: {fx: 1e-9}}"], "camera.fx = 1e-09; allowed: 10 to 10000 px"),
    (
        ["heart", "--scenario-text", "{robot: {physical: {payload_mass: 1e9}}}"],
        "robot.physical.payload_mass = 1000000000.0; allowed",
    ),
    (
        ["heart", "--scenario-text", "{plant: {slider_kp: 1e30}}"],
        "plant.slider_kp = 1e+30; allowed: 1 to 1e+08",
    ),
    (
        ["heart", "--scenario-text", "{camera: {render_window: [0, 0, 10, 10]}}"],
        "camera.render_window = [0.0, 0.0, 10.0, 10.0]; allowed: [] or [x0, y0, x1, y1] px inside the",
    ),
    (["heart", "--scenario-text", "{render_margin: -1}"], "render_margin = -1.0; allowed: 0 to 1000"),
    (["heart", "--scenario-text", "{first_points: 500}"], "first_points = 500; allowed: 0 to 322"),
    (["heart", "--scenario-text", "{robot: {modules: [{num_plates: 1000}, {}, {}]}}"], "num_plates = 1000"),
    (
        ["heart", "--scenario-text", "{robot: {modules: [{cable_angles_deg: [0, 0, 0]}, {}, {}]}}"],
        "10 deg apart",
    ),
    (
        ["heart", "--hardware", "--port", "/dev/null", "--camera", "0"],
        "--port /dev/null: not a serial device",
    ),
    (["heart", "--json", ""], "--json '': allowed: a file path"),
    (["heart", "--out", ""], "--out '': allowed: a folder path"),
    (["heart", "--robot", "/etc"], "--robot /etc: is a folder"),
    (["heart", "--scenario", "/dev/null"], "--scenario /dev/null: not a regular file"),
    (["show", "--record", ""], "--record '': allowed: a file path"),
    (["show", "--duration", "1e300"], "argument --duration: 1e300; allowed: > 0 and up to 86400 s"),
    (["campaign"], "the following arguments are required: EXPERIMENT"),
    (
        ["campaign", "dance"],
        "argument EXPERIMENT: invalid choice: 'dance' (choose from 'heart', 'velocity', 'plug')",
    ),
    (["campaign", "heart", "--sweep", "gain"], "--sweep 'gain'; allowed: FIELD=V1,V2,..."),
    (["campaign", "heart", "--sweep", "gain=3,,4"], "--sweep gain=3,,4: value ''; allowed: a number"),
    (["campaign", "heart", "--sweep", "gain=3,3"], "--sweep gain=3,3: each value once"),
    (["campaign", "heart", "--sweep", "gain=3", "--sweep", "gain=4"], "--sweep gain, gain: each field once"),
    (
        ["emulate-teensy", "--tables-at", "-1,0,0,0,0,0,0,0,0", "--duration", "1"],
        "--tables-at: table 1 at -1 m; allowed: -0.033 to 0.03 m",
    ),
    (["emulate-teensy", "--tables-at", "nan,0,0,0,0,0,0,0,0"], "allowed: finite numbers"),
    (["emulate-teensy", "--dead-switch", "10"], "--dead-switch: 10; allowed: 0-9"),
    (["campaign", "heart", "--sweep", "no_such=1,2"], "--sweep no_such=1: "),
    (["campaign", "heart", "--sweep", "gain=abc"], "--sweep gain=abc: "),
    (["campaign", "heart", "--sweep", "gain=2,100"], "--sweep gain=100: gain = 100.0; allowed: 0.001 to 30"),
    (
        ["campaign", "plug", "--sweep", "robot.physical.spring_rate=2000,1"],
        "--sweep robot.physical.spring_rate=1: robot.physical.spring_rate = 1.0; allowed: 10 to 1e+06 N/m",
    ),
    (["campaign", "heart", "--task", "plugin"], "unrecognized arguments: --task plugin"),
    (["campaign", "plug", "--points", "42"], "unrecognized arguments: --points 42"),
    (["campaign", "heart", "--points", "43"], "--points 43; allowed: 42, 82, 162, 322"),
    (["campaign", "heart", "--address", "10.0.0.1:6379"], "--address 10.0.0.1:6379: goes with --engine ray"),
    (["campaign", "heart", "--engine", "spark"], "argument --engine: invalid choice: 'spark'"),
    (["campaign", "heart", "--trials", "0"], "argument --trials: 0; allowed: 1-100000"),
    (["campaign", "heart", "--meshcat"], "unrecognized arguments: --meshcat"),
    (["campaign", "plug", "--hardware"], "unrecognized arguments: --hardware"),
    (
        ["campaign", "plug", "--scenario-text", "{station: {backend: emulator, camera: '0'}}"],
        "station.backend = 'emulator'; allowed: 'simulated' in a campaign",
    ),
    (["campaign", "heart", "--out", "/dev/null"], "--out /dev/null: exists and is not a folder"),
    (["warp"], "argument command: invalid choice: 'warp'"),
    ([], "the following arguments are required: command"),
    (["fk", "--q", Q, "--frobnicate"], "unrecognized arguments: --frobnicate"),
    # options a command never reads are refused, not ignored
    (["dataset", "--out", "set", "--robot", "r.yaml"], "unrecognized arguments: --robot r.yaml"),
    (["detector", "eval", "--data", "set", "--robot", "r.yaml"], "unrecognized arguments: --robot r.yaml"),
    (["emulate-teensy", "--robot", "r.yaml"], "unrecognized arguments: --robot r.yaml"),
    (["velocity", "--seed", "3"], "unrecognized arguments: --seed 3"),
    (["velocity", "--hardware"], "unrecognized arguments: --hardware"),
    (["dataset", "--out", "set", "--every", "5"], "--every 5: goes with --from-video"),
    (["dataset", "--out", "set", "--from-video", "/etc", "--images", "3"], "--images: not with --from-video"),
    (["dataset", "--out", "set", "--from-video", "/no/such.mp4"], "--from-video /no/such.mp4: no such file"),
    # out of range
    (["emulate-teensy", "--delay", "1e9"], "argument --delay: 1e9; allowed: 0 to 1 s"),
    (["emulate-teensy", "--duration", "0"], "argument --duration: 0; allowed: > 0 and up to 86400 s"),
    (["emulate-teensy", "--unplug-at", "-3"], "argument --unplug-at: -3; allowed: > 0 and up to 86400 s"),
    (["detector", "eval", "--data", "set", "--input-size", "100"], "allowed: a multiple of 32 in 64-1280"),
    (["plug", "--scenario-text", "{detect_every: 0}"], "detect_every = 0; allowed: 1 to 30 frames"),
    (["heart", "--scenario-text", "{camera: {fps: 500}}"], "camera.fps = 500.0; allowed: 1 to 240 Hz"),
    (
        ["heart", "--scenario-text", "{station: {backend: moon}}"],
        "station.backend = 'moon'; allowed: 'simulated'",
    ),
    (["config", "moon"], "argument what: invalid choice: 'moon'"),
    # a key given twice: the last would have won without a word
    (["heart", "--scenario-text", "{gain: 3, gain: 5}"], "--scenario-text: gain: given twice (line 1)"),
    (["plug", "--scenario-text", "{socket: {friction: 0.2, friction: 0.4}}"], "friction: given twice"),
    # outputs: regular files and folders only, checked before any work
    (["heart", "--json", "/dev/null"], "--json /dev/null: not a regular file"),
    (["campaign", "heart", "--json", "/proc/x"], "--json /proc/x: its folder takes no new file"),
    (["show", "--record", "/dev/null"], "--record /dev/null: not a regular file"),
    (["detector", "eval", "--data", "/etc", "--json", "/dev/zero"], "no images/test folder"),
    (["plug", "--model", "/etc/hostname"], "--model /etc/hostname: allowed: an ONNX model (.onnx)"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a)[:60] for a, _ in BAD])
def test_bad_input_gets_one_clear_line_and_exit_2(run_cli, argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a refused run must write nothing: not even the default out/
    status, out, err = run_cli(*argv)
    assert status == 2, err
    assert out == "" if "--json" not in argv else json.loads(out)["exit_status"] == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert message in lines[0], lines[0]
    assert lines[0].startswith("ckm")
    assert not (tmp_path / "out").exists()


def test_bad_robot_yaml_fields_are_named(run_cli, tmp_path):
    for text, message in [
        ("modules: [{length: -0.17}, {}, {}]", "modules[0].length = -0.17"),
        ("limits: {max_bending_deg: 500}", "limits.max_bending_deg = 500.0; allowed: (0, 180]"),
        ("no_such: 1", "--robot"),
        ("modules: [{}, {plate_mass: .nan}, {}]", "modules[1].plate_mass = nan"),
        ("[1, 2", "--robot"),
    ]:
        path = robot_yaml(tmp_path, text)
        status, _, err = run_cli("fk", "--q", Q, "--robot", path)
        assert status == 2 and text and message in err and len(err.strip().splitlines()) == 1, err


def test_json_errors_are_machine_readable(run_cli):
    status, out, err = run_cli("heart", "--points", "50", "--json")
    assert status == 2
    payload = json.loads(out)
    assert payload["exit_status"] == 2 and payload["command"] == "heart"
    assert payload["error"] in err
    status, out, _ = run_cli("velocity", "--dt", "0", "--json")
    assert status == 2 and "--dt" in json.loads(out)["error"]


def test_number_lists_may_start_with_a_minus_sign(run_cli):
    status, out, err = run_cli("fk", "--q", "-1,0,0.17,0,0,0.17,0,0,0.17", "--json")
    assert status == 0, err
    assert json.loads(out)["position"][2] == pytest.approx(0.67, abs=1e-3)
    status, out, err = run_cli("ik", "--target", "-0.1,0.2,0.55", "--json")
    assert status == 0, err
    assert json.loads(out)["reached"] == pytest.approx([-0.1, 0.2, 0.55], abs=1e-5)


def test_a_refused_run_keeps_the_previous_results(run_cli, tmp_path):
    status, _, err = run_cli("velocity", "--out", tmp_path, "--duration", "0.2", "--dt", "0.004")
    assert status == 0, err
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert before["velocity_kinematics.json"]
    for argv in (["--dt", "0"], ["--dt", "0.09", "--duration", "0.04"], ["--duration", "nan"]):
        status, _, _ = run_cli("velocity", "--out", tmp_path, *argv)
        assert status == 2
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    (tmp_path / "heart.json").write_text('{"kept": true}')
    status, _, _ = run_cli("heart", "--out", tmp_path, "--scenario-text", "{gain: -1}")
    assert status == 2 and json.loads((tmp_path / "heart.json").read_text()) == {"kept": True}


def test_velocity_runs_past_the_straight_pose(run_cli, tmp_path):
    """The paper-form integration takes a module through kappa = 0 (phi flips) instead of failing."""
    status, out, err = run_cli("velocity", "--out", tmp_path, "--duration", "6", "--dt", "0.004", "--json")
    assert status == 0, err
    runs = [r for d in json.loads(out)["results"].values() for r in d["runs"]]
    assert len(runs) == 6 and all(r["times_s"][-1] == pytest.approx(6.0) for r in runs)


def test_emulator_link_path_that_is_its_own_link_is_reused(run_cli, tmp_path):
    """A stale link of an earlier emulator (pointing at a pty) is taken over; anything else is refused."""
    import os

    link = tmp_path / "teensy"
    os.symlink("/dev/pts/999", link)
    status, out, err = run_cli("emulate-teensy", "--link", link, "--duration", "0.3")
    assert status == 0, err
    assert out.strip() == str(link)
    other = tmp_path / "not-a-pty"
    os.symlink("/etc/hostname", other)
    status, _, err = run_cli("emulate-teensy", "--link", other, "--duration", "0.3")
    assert status == 2 and "is not an emulator's link" in err
    assert os.readlink(other) == "/etc/hostname"


def test_short_heart_run_to_a_fresh_folder_still_works(run_cli, tmp_path):
    """The checks refuse only what is bad: a nested --out and --json FILE folder are created."""
    out = tmp_path / "a" / "b"
    status, _, err = run_cli(
        "heart", "--points", "42", "--runs", "1", "--jobs", "1", "--out", out,
        "--json", tmp_path / "c" / "h.json", "--scenario-text", SHORT,
    )  # fmt: skip
    assert status == 0, err
    assert json.loads((tmp_path / "c" / "h.json").read_text())["status"] == "complete"


def test_a_robot_yaml_with_a_key_twice_is_refused(run_cli, tmp_path):
    path = robot_yaml(tmp_path, "limits: {spring_travel: 0.02}\nlimits: {spring_travel: 0.03}\n")
    status, _, err = run_cli("fk", "--q", Q, "--robot", path)
    assert status == 2 and "--robot: limits: given twice (line 2)" in err


def test_a_model_with_other_classes_is_refused_before_any_trial(run_cli, tmp_path):
    """A 3-class network where the socket/plug pair is expected: refused when loaded, before a trial."""
    from yolo_stand_in import write_stand_in_onnx

    model = write_stand_in_onnx(tmp_path / "three.onnx", 320, num_classes=3)
    out = tmp_path / "out"
    status, _, err = run_cli("plug", "--model", model, "--trials", "1", "--out", out)
    assert status == 2 and "outputs 3 classes; it is used with 2 (socket, plug)" in err, err
    assert not out.exists()


def _tiny_set(folder, label="0 0.5 0.5 0.2 0.2", names=("socket", "plug"), image=True):
    import cv2
    import numpy as np

    (folder / "images" / "test").mkdir(parents=True)
    (folder / "labels" / "test").mkdir(parents=True)
    (folder / "data.yaml").write_text(f"names: {list(names)}\n")
    if image:
        cv2.imwrite(str(folder / "images" / "test" / "a.jpg"), np.full((48, 64, 3), 90, np.uint8))
    if label is not None:
        (folder / "labels" / "test" / "a.txt").write_text(label + "\n")
    return folder


@pytest.mark.parametrize(
    "kind, message",
    [
        ("no labels", "no labels in labels/test"),
        ("class 7", "a.txt:1: '7 0.5 0.5 0.2 0.2'; allowed: CLASS X Y W H with CLASS 0-1 (socket, plug)"),
        ("other classes", "data.yaml names ['cat', 'dog']; allowed: the model's classes ['socket', 'plug']"),
        ("corrupt image", "images/test/b.jpg is not a readable image"),
        ("box outside", "a.txt:1: '0 1.5 0.5 0.2 0.2'"),
    ],
)
def test_detector_eval_checks_the_set_against_the_model(run_cli, tmp_path, kind, message):
    data = {
        "no labels": lambda: _tiny_set(tmp_path / "s", label=None),
        "class 7": lambda: _tiny_set(tmp_path / "s", label="7 0.5 0.5 0.2 0.2"),
        "other classes": lambda: _tiny_set(tmp_path / "s", names=("cat", "dog")),
        "corrupt image": lambda: _tiny_set(tmp_path / "s"),
        "box outside": lambda: _tiny_set(tmp_path / "s", label="0 1.5 0.5 0.2 0.2"),
    }[kind]()
    if kind == "corrupt image":
        (data / "images" / "test" / "b.jpg").write_bytes(b"\xff\xd8 not a jpeg")
    status, out, err = run_cli("detector", "eval", "--data", data, "--json", tmp_path / "f.json")
    assert status == 2 and message in err, err
    assert not (tmp_path / "f.json").exists()


def test_from_video_on_a_folder_without_images_is_refused(run_cli, tmp_path):
    (tmp_path / "empty").mkdir()
    status, _, err = run_cli("dataset", "--out", tmp_path / "set", "--from-video", tmp_path / "empty")
    assert status == 2 and "a folder with no image" in err


def test_a_camera_file_that_is_not_a_video_is_refused_before_the_emulator_starts(run_cli, tmp_path):
    import os

    from conftest import descendants

    fake = tmp_path / "camera.mp4"
    fake.write_text("not a video")
    before = descendants(os.getpid())
    status, _, err = run_cli("heart", "--hardware", "--port", "emulator", "--camera", fake, "--out", tmp_path)
    assert status == 2 and "--camera" in err and "not a video OpenCV can read" in err
    assert descendants(os.getpid()) <= before  # no emulator was spawned
    assert not (tmp_path / "teensy-emulator").exists()


def test_show_on_a_busy_port_is_refused(run_cli):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        if port < 1024:
            pytest.skip("the system gave a privileged port")
        status, _, err = run_cli("show", "--port", port, "--duration", "0.1")
    assert status == 2 and f"--port {port}: in use" in err


def test_a_json_file_on_a_character_device_leaves_the_device_alone(run_cli, tmp_path):
    import os
    import stat

    status, _, err = run_cli("velocity", "--out", tmp_path, "--json", "/dev/null")
    assert status == 2 and "not a regular file" in err
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.fixture
def toy(monkeypatch):
    from diagrams.experiments import registry

    monkeypatch.setitem(registry.EXPERIMENTS, "toy", "toy_experiment")


def test_a_rerun_moves_the_earlier_run_aside_and_loses_nothing(run_cli, tmp_path, toy):
    out = tmp_path / "out"
    assert run_cli("toy", "--trials", "2", "--jobs", "1", "--out", out)[0] == 0
    first = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != ".ckm-lock"}
    assert set(first) == {"walk.json", "walk_1d_1.json", "walk_1d_2.json", "walk_2d_1.json", "walk_2d_2.json"}
    status, _, _ = run_cli(
        "toy", "--trials", "2", "--jobs", "1", "--out", out, "--scenario-text", "{step: 9}"
    )
    assert status == 2  # refused: nothing moved, nothing written
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name in first} == first
    status, _, err = run_cli(
        "toy", "--trials", "1", "--seed", "5", "--dims", "1", "--jobs", "1", "--out", out
    )
    assert status == 0, err
    (aside,) = out.glob("earlier-*")
    assert f"moved the earlier run's files in {out} to {aside}" in err
    assert {p.name: p.read_bytes() for p in aside.iterdir()} == first  # every earlier file, unchanged
    assert json.loads((out / "walk.json").read_text())["planned_trials"] == 1
    assert sorted(p.name for p in out.glob("walk*")) == ["walk.json", "walk_1d_1.json"]  # this run's alone


def test_a_second_run_on_a_held_folder_is_refused_with_the_holder_s_pid(run_cli, tmp_path, toy):
    import os

    from diagrams import outputs

    out = tmp_path / "out"
    with outputs.hold(out):
        for argv in (["toy"], ["campaign", "toy"]):
            status, _, err = run_cli(*argv, "--trials", "1", "--jobs", "1", "--out", out)
            assert status == 2 and f"--out {out}: in use by another ckm run (pid {os.getpid()})" in err, err
    assert not (out / "walk.json").exists() and not (out / "trials").exists()
    assert run_cli("toy", "--trials", "1", "--jobs", "1", "--out", out)[0] == 0  # free again
