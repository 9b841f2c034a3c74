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
    (["heart", "--scenario-text", "{plant: {spring_rate: -5}}"], "plant.spring_rate = -5.0; allowed"),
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
        ["heart", "--scenario-text", "{plant: {payload_mass: 1e9}}"],
        "plant.payload_mass = 1000000000.0; allowed",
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
    (["campaign", "heart", "--sweep", "no_such=1,2"], "--sweep no_such=1: "),
    (["campaign", "heart", "--sweep", "gain=abc"], "--sweep gain=abc: "),
    (["campaign", "heart", "--sweep", "gain=2,100"], "--sweep gain=100: gain = 100.0; allowed: 0.001 to 30"),
    (
        ["campaign", "plug", "--sweep", "plant.spring_rate=2000,1"],
        "--sweep plant.spring_rate=1: plant.spring_rate = 1.0; allowed: 10 to 1e+06 N/m",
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
