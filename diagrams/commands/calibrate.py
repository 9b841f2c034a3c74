"""``ckm calibrate camera``: a camera's intrinsics and distortion from views of a ChArUco board or a
chessboard (``ckm_drake/camera_calibration.py``), written as a camera YAML that a scenario takes."""

import sys
import time
from pathlib import Path

from diagrams.checks import check_camera_source, check_teensy_port, existing_file, writable_file
from diagrams.commands.common import emit, json_file
from diagrams.options import add_json, finite_number, integer

HELP = "a camera's intrinsics and distortion from views of a calibration board"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def board_from(args):
    from ckm_drake.camera_calibration import Board

    try:
        columns, rows = (int(v) for v in args.board_size.lower().split("x"))
    except ValueError:
        raise ValueError(
            f"--board-size {args.board_size}: allowed: COLUMNSxROWS squares, such as 9x6"
        ) from None
    try:
        return Board(args.board, columns, rows, args.square, args.marker, args.dictionary)
    except ValueError as e:  # named by the option that set the field
        fields = (("squares", "--board-size"), ("marker", "--marker"), ("square", "--square"),
                  ("dictionary", "--dictionary"))  # fmt: skip
        option = next((o for word, o in fields if word in str(e)), "--board")
        raise ValueError(f"{option}: {e}") from None


def _images(folder: Path):
    import cv2

    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise ValueError(f"--images {folder}: no images ({', '.join(IMAGE_SUFFIXES)}) in it")
    for path in files:
        grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if grey is None:
            raise ValueError(f"--images: {path} does not decode as an image")
        yield path.name, grey


def _capture(source: str, board, views: int, every: float, duration: float):
    """Frames from a live camera in which the board is found, ``every`` [s] apart, until ``views`` or
    ``duration`` [s]: move the board between them."""
    from diagrams.stations.session import camera_driver

    taken, last, sequence = [], -1e9, None
    with camera_driver(source) as camera:
        end = time.monotonic() + duration
        while len(taken) < views and time.monotonic() < end:
            frame = camera.latest()
            now = time.monotonic()
            if frame is None or frame.sequence == sequence or now - last < every:
                time.sleep(0.02)
                continue
            sequence = frame.sequence
            if board.detect(frame.rgb):
                taken.append((f"frame{frame.sequence}", frame.rgb))
                last = now
                print(f"\rview {len(taken)}/{views}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return taken


def camera_yaml(c, board, n_views: int) -> str:
    """The calibration as a scenario's ``camera`` block (the principal point in the config's convention:
    OpenCV's + 0.5)."""
    return (
        f"# ckm calibrate camera: {n_views} views of a {board.kind} board, RMS reprojection "
        f"{c.rms_reprojection_px:.3f} px\n"
        f"# distortion (OpenCV's k1, k2, p1, p2, k3): {', '.join(f'{v:.6g}' for v in c.distortion)}\n"
        "# (recorded, not applied: the servo and the tracker are pinhole models)\n"
        "camera:\n"
        f"  width: {c.width}\n  height: {c.height}\n"
        f"  fx: {c.fx:.4f}\n  fy: {c.fy:.4f}\n  cx: {c.cx + 0.5:.4f}\n  cy: {c.cy + 0.5:.4f}\n"
    )


def run(args) -> None:
    import cv2

    from ckm_drake.camera_calibration import calibrate

    board = board_from(args)
    if args.write_board:
        out = writable_file("--write-board", args.write_board)
        cv2.imwrite(str(out), board.image(args.pixels_per_square))
        w, h = board.size_m
        emit(args, {"board": str(out), "width_m": w, "height_m": h},
             f"wrote {out}: print it at {w * 1000:.0f} x {h * 1000:.0f} mm of squares "
             f"({board.square * 1000:g} mm each; measure one after printing)")  # fmt: skip
        return
    if (args.images is None) == (args.camera is None):
        raise ValueError("--images DIR or --camera SRC: one of them (or --write-board FILE)")
    out = writable_file("--out", args.out)
    json_path = json_file(args)
    if args.images is not None:
        folder = Path(args.images)
        if not folder.is_dir():
            raise ValueError(f"--images {args.images}: no such folder")
        views = list(_images(folder))
    else:
        check_camera_source(args.camera, "--camera")
        views = _capture(args.camera, board, args.views, args.every, args.duration)
    c = calibrate(views, board, min_views=args.min_views)
    used = sum(v["used"] for v in c.views)
    out.write_text(camera_yaml(c, board, used))
    payload = {**c.to_dict(), "board": board.__dict__, "camera_yaml": str(out)}
    if json_path:
        from diagrams.runner import write_json

        write_json(Path(json_path), payload)
    worst = max((v for v in c.views if v["used"]), key=lambda v: v["rms_px"])
    text = (
        f"{used} of {len(c.views)} views: fx {c.fx:.2f}, fy {c.fy:.2f}, cx {c.cx:.2f}, cy {c.cy:.2f} px "
        f"(OpenCV's pixel centres); RMS reprojection {c.rms_reprojection_px:.3f} px (worst view "
        f"{worst['name']}: {worst['rms_px']:.3f} px); board attitudes spread {c.tilt_spread_deg:.0f} deg\n"
        f"wrote {out} (use it with --scenario {out})"
    )
    emit(args, payload, text)


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="calibrate the camera", description="calibrate the camera")
    kinds = p.add_subparsers(dest="what", required=True, metavar="camera|robot")
    c = kinds.add_parser("camera", help=HELP, description=HELP)
    c.add_argument("--images", help="a folder of views of the board")
    c.add_argument("--camera", help="a live camera: a device index, a stream URL or 'realsense'")
    c.add_argument("--board", choices=["charuco", "chessboard"], default="charuco")
    c.add_argument("--board-size", dest="board_size", default="9x6", help="squares, COLUMNSxROWS (9x6)")
    c.add_argument("--square", type=finite_number(0.001, 1.0, "m"), default=0.03, help="square [m] (0.03)")
    c.add_argument("--marker", type=finite_number(0.0005, 1.0, "m"), default=0.022,
                   help="ChArUco marker [m] (0.022)")  # fmt: skip
    c.add_argument("--dictionary", default="DICT_5X5_100", help="ChArUco markers (DICT_5X5_100)")
    c.add_argument("--min-views", dest="min_views", type=integer(3, 1000), default=10)
    c.add_argument("--views", type=integer(3, 1000), default=20, help="--camera: views to take (20)")
    c.add_argument("--every", type=finite_number(0.0, 60.0, "s"), default=1.0,
                   help="--camera: seconds between views (1)")  # fmt: skip
    c.add_argument("--duration", type=finite_number(1.0, 3600.0, "s"), default=120.0,
                   help="--camera: give up after (120 s)")  # fmt: skip
    c.add_argument("--out", default="out/camera.yaml", help="the camera YAML (out/camera.yaml)")
    c.add_argument("--write-board", dest="write_board", help="write the board to print (PNG) and stop")
    c.add_argument("--pixels-per-square", dest="pixels_per_square", type=integer(20, 1000), default=200)
    add_json(c, True)
    c.set_defaults(func=run)
    register_robot(kinds)


ROBOT_HELP = "a robot's physical parameters from tip-camera views of a fixed ChArUco board"


def run_robot(args) -> None:
    from pydrake.common.yaml import yaml_dump_typed

    from ckm_drake.flight_log.reader import LogError
    from ckm_drake.robot_calibration import RobotCalibrationError
    from diagrams.calibration import robot_session as rs
    from diagrams.commands.common import robot_params
    from diagrams.scenario_yaml import load_typed

    sources = [bool(args.simulate), args.port is not None, args.log is not None]
    if sum(sources) != 1:
        raise ValueError("--simulate, --port PATH|emulator or --log FILE: exactly one of them")
    logged = ""
    if args.log is not None:  # the session's own board, camera and model, unless --scenario says otherwise
        try:
            records, logged = rs.records_from_log(existing_file("--log", args.log))
        except LogError as e:
            raise ValueError(f"--log {args.log}: {e}") from None
    if args.scenario is not None:
        scenario = load_typed(rs.RobotCalibrationScenario, existing_file("--scenario", args.scenario))
    else:
        scenario = load_typed(rs.RobotCalibrationScenario, text=logged or None)
    model = robot_params(args)
    if model is not None:
        scenario.robot = model
    if args.plant_robot is not None:
        if not args.simulate:
            raise ValueError("--plant-robot: only with --simulate (the simulated robot)")
        existing_file("--plant-robot", args.plant_robot)
        scenario.plant.robot_file = args.plant_robot
    if args.poses is not None:
        scenario.poses = args.poses
    if args.port is not None:
        check_teensy_port(args.port)
        scenario.station.backend = "emulator" if args.port == "emulator" else "robot"
        scenario.station.port, scenario.station.camera = args.port, args.camera
        scenario.station.parked = args.parked
    rs.validate_scenario(scenario)
    if args.simulate:
        from ckm_drake.plant import simulated_robot

        simulated_robot(scenario.robot, scenario.plant)  # --plant-robot's errors, before any work
    out = writable_file("--out", args.out)
    json_path = json_file(args)
    log_path = out.with_suffix(".mcap")
    if args.log is not None:
        source = f"the log {args.log}"
        log_path = None
    else:
        writable_file("--out", str(log_path))
        set_points = rs.plan(scenario, args.seed)
        _keep_earlier(out, [out.name, log_path.name])
        records = _session(args, scenario, set_points, log_path)
        source = f"{len(records)} poses"
    views, seen = rs.views_of(records, scenario)
    if not views:
        raise RobotCalibrationError(
            f"the board was never seen (>= {scenario.min_corners} corners) in {len(records)} views; "
            f"corners found per view: {', '.join(str(v['corners']) for v in seen)}"
        )
    report = rs.calibrate(scenario, views)
    fitted = report.pop("robot")
    if args.log is not None:
        _keep_earlier(out, [out.name])
    out.write_text(
        f"# ckm calibrate robot: fitted from {source} ({report['views']['fitted']} views, "
        f"{report['views']['held_out']} held out)\n" + yaml_dump_typed(fitted)
    )
    payload = {**report, "seen": seen, "robot_yaml": str(out), "log": str(log_path) if log_path else args.log}
    if json_path:
        from diagrams.runner import write_json

        write_json(Path(json_path), payload)
    p, e = report["parameters"], report["tip_error_mm"]
    text = (
        f"{report['views']['fitted']} views fitted, {report['views']['held_out']} held out (of "
        f"{len(records)}): reprojection RMS {report['reprojection_rms_px']['after']:.3f} px\n"
        f"spring rate {p['spring_rate']['fitted']:.1f} +/- {p['spring_rate']['std']:.1f} N/m "
        f"(was {p['spring_rate']['initial']:g}); payload {1000 * p['payload_mass']['fitted']:.1f} +/- "
        f"{1000 * p['payload_mass']['std']:.1f} g (was {1000 * p['payload_mass']['initial']:g})\n"
        "home offsets [mm]: "
        + ", ".join(f"{1000 * p[f'home_offsets[{k}]']['fitted']:.3f}" for k in range(9))
        + (f" (not seen, kept: {', '.join(report['undetermined'])})" if report["undetermined"] else "")
        + f"\nheld-out tip error against the {e['against']}: before {e['before']['rms']:.2f} mm RMS "
        f"({e['before']['max']:.2f} max), after {e['after']['rms']:.2f} mm RMS "
        f"({e['after']['max']:.2f} max)\n"
        f"wrote {out}" + (f" and the session's log {log_path}" if log_path else "")
    )
    emit(args, payload, text)


def _keep_earlier(out: Path, names: list[str]) -> None:
    """An earlier session's fitted YAML and log, moved aside before this one writes its own."""
    from diagrams.outputs import set_aside

    aside = set_aside(out.parent, names)
    if aside is not None:
        print(f"ckm calibrate robot: moved the earlier {', '.join(names)} to {aside}", file=sys.stderr)


def _session(args, scenario, set_points, log_path: Path) -> list[dict]:
    """Runs the session (simulated, or on the robot or the emulator), logging every view."""
    import contextlib

    from diagrams.calibration import robot_session as rs
    from diagrams.flight import recording
    from diagrams.stations.session import hardware_session

    def progress(message: str) -> None:
        if not args.json:
            print(f"\r{message}   ", end="", file=sys.stderr, flush=True)

    station = scenario.station
    with contextlib.ExitStack() as stack:
        hardware = None
        if station.on_hardware:
            cam = scenario.camera
            hardware = stack.enter_context(
                hardware_session(
                    station.link_port,
                    station.camera,
                    log_path.parent,
                    args.device,
                    (cam.width, cam.height, int(cam.fps)),
                    "parked" if station.parked else "switches",
                )  # fmt: skip
            )
            hardware.adopt_intrinsics(scenario.camera)
        run = {"seed": args.seed, "poses": len(set_points)}
        writer = stack.enter_context(recording.open_log(log_path, "calibrate_robot", scenario, run))
        try:
            return rs.collect(scenario, set_points, writer=writer, hardware=hardware, progress=progress)
        finally:
            if not args.json:
                print(file=sys.stderr)


def register_robot(kinds) -> None:
    r = kinds.add_parser("robot", help=ROBOT_HELP, description=ROBOT_HELP)
    r.add_argument("--simulate", action="store_true", help="the simulated robot (see --plant-robot)")
    r.add_argument("--port", help="the Teensy's serial port, or 'emulator' for a dry run")
    r.add_argument("--log", help="fit again from a session's log (.mcap), without the robot")
    r.add_argument("--device", choices=["python", "firmware"], default="python",
                   help="with --port emulator: the Python emulator or the firmware's PC build")  # fmt: skip
    r.add_argument("--parked", action="store_true", help="the tables stand at home: zero them, do not home")
    r.add_argument("--camera", default="realsense", help="with --port: the tip camera (realsense)")
    r.add_argument("--plant-robot", dest="plant_robot", help="with --simulate: the simulated robot's YAML")
    r.add_argument("--robot", help="the model's robot YAML, where the fit starts (the eye-in-hand robot)")
    r.add_argument("--scenario", help="the session's YAML (the board, the camera, the settling)")
    r.add_argument("--poses", type=integer(8, 500), help="static poses to visit (24)")
    r.add_argument("--seed", type=integer(0, 2**32 - 1), default=0, help="the poses' random draw (0)")
    r.add_argument("--out", default="out/robot_fitted.yaml",
                   help="the fitted robot YAML (out/robot_fitted.yaml), its session log beside")  # fmt: skip
    add_json(r, True)
    r.set_defaults(func=run_robot)
