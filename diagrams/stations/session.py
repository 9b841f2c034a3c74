"""Opens the robot for a session and always closes it: the Teensy link (or a spawned emulator) and the
camera; faults cleared and the tables homed on their end-stop switches (or zeroed where they stand, when
parked) before, disabled (stopped) after, also on an error, Ctrl-C, SIGTERM or SIGHUP. Each run in
between enables the robot for its own duration (``Hardware.armed``)."""

import contextlib
import dataclasses
import os
import subprocess
import sys
from pathlib import Path

from diagrams.signals import stop_signals_deferred
from hardware_interface.cameras import LogCamera, OpenCvCamera
from hardware_interface.protocol import Command
from hardware_interface.realsense import RealSenseCamera
from hardware_interface.teensy_link import TeensyLink


def warm_up() -> None:
    """Compiles the kinematics kernels now: a first compile inside a run would pause the set-point
    stream for seconds, and the Teensy's watchdog would stop the robot."""
    import numpy as np

    from ckm_drake import equilibrium
    from ckm_drake.kinematics import Coordinates, tool_jacobian
    from ckm_drake.params import RobotParams

    robot = RobotParams()
    for coords in Coordinates:
        tool_jacobian(robot, np.zeros(9 if coords is Coordinates.ARC else 6) + 0.1, coords)
    equilibrium.solve(equilibrium.static_model(robot), robot.sliders.home)  # the station's estimate


@dataclasses.dataclass
class Hardware:
    """The real robot (or the emulator): its link and camera driver, opened by :func:`hardware_session`."""

    link: TeensyLink
    camera: object

    def camera_intrinsics(self) -> dict | None:
        """The camera's own intrinsics [px] (a RealSense's, read from the device, with its distortion; a
        log's, from its calibration), or None (an OpenCV camera does not say). The principal point is in
        OpenCV's convention, as the detectors' (``SimCameraConfig.intrinsics``)."""
        intr = getattr(self.camera, "intrinsics", None)
        if intr is not None:
            return {
                "source": "device", "width": intr.width, "height": intr.height, "fx": intr.fx,
                "fy": intr.fy, "cx": intr.cx, "cy": intr.cy, "depth_scale_m": intr.depth_scale,
                "distortion": {"model": intr.model, "coeffs": list(intr.coeffs)},
            }  # fmt: skip
        K = getattr(self.camera, "K", None)
        if K is not None:
            width, height = self.camera.size
            return {"source": "log", "width": width, "height": height, "fx": float(K[0, 0]),
                    "fy": float(K[1, 1]), "cx": float(K[0, 2]), "cy": float(K[1, 2])}  # fmt: skip
        return None

    def adopt_intrinsics(self, camera_config) -> dict | None:
        """Sets the scenario's camera (a ``SimCameraConfig``) to the camera's own intrinsics, so that the
        servo and the tracker use them; returns them (None: the scenario's stand). ValueError where the
        camera's image size is not the scenario's."""
        intr = self.camera_intrinsics()
        if intr is None:
            return None
        if (intr["width"], intr["height"]) != (camera_config.width, camera_config.height):
            raise ValueError(
                f"camera.width x camera.height = {camera_config.width} x {camera_config.height}; the "
                f"camera's frames are {intr['width']} x {intr['height']} ({intr['source']})"
            )
        camera_config.fx, camera_config.fy = intr["fx"], intr["fy"]
        # the camera's principal point is OpenCV's (pixel (0, 0) centred at (0, 0)); the config's, Drake's
        camera_config.cx, camera_config.cy = intr["cx"] + 0.5, intr["cy"] + 0.5
        return intr

    @contextlib.contextmanager
    def armed(self):
        """Enabled for one diagram's run, disabled (sliders stopped) after it, also on an error: between
        runs nothing streams set-points, and a disabled robot does not trip the watchdog meanwhile."""
        self.link.command(Command.ENABLE)
        try:
            yield
        finally:
            with stop_signals_deferred():
                self.link.command(Command.DISABLE)


HOMING = ("switches", "parked", "none")


def spawn_emulator(link_path: str, device: str) -> subprocess.Popen:
    """A Teensy emulator behind the pty ``link_path`` that ends with this process: the Python one
    (``hardware_interface.emulator_process``) or the firmware's core built for the PC."""
    parent = ["--parent-pid", str(os.getpid())]
    if device == "firmware":
        from diagrams.firmware import firmware_device

        argv = [str(firmware_device()), "--link", link_path, *parent]
    else:
        argv = [sys.executable, "-m", "hardware_interface.emulator_process", "--link", link_path, *parent]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, text=True)


def camera_driver(source: str, mode: tuple = (640, 480, 30)):
    """The driver of a camera source (not yet started): 'realsense' (at ``mode``, (width, height, fps)),
    a flight log (.mcap), or what OpenCV opens (a device index, a video file, a stream URL)."""
    if source == "realsense":
        width, height, fps = mode
        return RealSenseCamera(width=width, height=height, fps=fps)
    if source.endswith(".mcap"):
        return LogCamera(source)
    return OpenCvCamera(int(source) if source.isdigit() else source)


@contextlib.contextmanager
def hardware_session(
    port: str,
    camera: str,
    out_dir: str | Path,
    device: str = "python",
    mode: tuple = (640, 480, 30),
    homing: str = "switches",
):
    """Yields a :class:`Hardware`; the link logs every frame to OUT/teensy.log. With ``port`` 'emulator',
    ``device`` says which emulator is spawned: 'python' or 'firmware' (the C++ core built for the PC).
    ``mode``: (width, height, fps) the RealSense streams at (the scenario's camera's). An empty ``camera``
    opens none. ``homing``: 'switches' (HOME: each table to its end-stop switch and back to its zero),
    'parked' (ZERO: the tables stand at home) or 'none' (not homed: nothing can be enabled)."""
    if homing not in HOMING:
        raise ValueError(f"homing {homing!r}; allowed: {', '.join(HOMING)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    warm_up()
    emulator = None
    link = cam = None
    try:
        if port == "emulator":
            # not resolve(): that follows the last run's link to its pty, which is gone
            link_path = os.path.abspath(out / "teensy-emulator")
            emulator = spawn_emulator(link_path, device)
            port = emulator.stdout.readline().strip()
            if not port:
                raise RuntimeError("the Teensy emulator did not start")
        link = TeensyLink(port, log_path=out / "teensy.log")
        link.command(Command.CLEAR_FAULT)
        if homing == "switches":
            link.home()
        elif homing == "parked":
            link.command(Command.ZERO)
        if camera:  # none for jogging; started after the homing (a video file plays from its start)
            cam = camera_driver(camera, mode)
            cam.start()
        yield Hardware(link, cam)
    finally:
        with stop_signals_deferred():  # a second Ctrl-C or a SIGTERM must not cut the clean-up short
            if link is not None:
                with contextlib.suppress(Exception):
                    link.command(Command.DISABLE)  # stops the sliders where they are
                link.close()
            if cam is not None:
                cam.stop()
            if emulator is not None:
                emulator.terminate()
                try:
                    emulator.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    emulator.kill()
