"""``ckm calibrate camera``: a camera's intrinsics and distortion from views of a ChArUco board or a
chessboard (``ckm_drake/camera_calibration.py``), written as a camera YAML that a scenario takes."""

import sys
import time
from pathlib import Path

from diagrams.checks import check_camera_source, writable_file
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
    kinds = p.add_subparsers(dest="what", required=True, metavar="camera")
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
