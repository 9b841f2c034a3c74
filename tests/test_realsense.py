"""The RealSense path through the RealSense SDK itself: pyrealsense2's ``software_device`` takes rendered
colour and depth frames with their intrinsics, as a D435i on USB would deliver them, and the driver
(``hardware_interface/realsense.py``) and the hardware station's camera must give back those pixels, that
depth and those intrinsics."""

import threading
import time

import numpy as np
import pytest

from hardware_interface.cameras import CameraError

try:
    from hardware_interface.realsense import import_pyrealsense2

    rs = import_pyrealsense2()
except CameraError as e:  # the SDK's wheel exists for some platforms only (the test extra says which)
    pytest.skip(f"pyrealsense2: {e}", allow_module_level=True)

from hardware_interface.realsense import ModeError, RealSenseCamera  # noqa: E402

W, H, FPS = 160, 120, 30
DEPTH_UNIT = 0.001  # the D435i's z16 unit [m]


def rendered_frames():
    """A colour and a depth image of a simulated scene (the heart's screen with the laser dot, seen from
    0.3 m above by a camera at a reduced size) and that camera's config."""
    from pydrake.systems.analysis import Simulator

    from ckm_drake.images import image_to_rgb
    from diagrams.experiments.heart.scene import screen_scene
    from diagrams.stations.sim import make_sim_station
    from systems.sim_camera import SimCameraConfig

    cam = SimCameraConfig(
        width=W, height=H, fx=120.0, fy=121.0, cx=79.25, cy=60.5, noise_std=2.0, xyz=[0.01, -0.02, 1.2],
        rpy_deg=[180.0, 0.0, 0.0], depth=True, depth_min_range=0.1,
    )  # fmt: skip
    station, _ = make_sim_station(camera=cam, scene=screen_scene(0.9))
    simulator = Simulator(station)
    ctx = simulator.get_mutable_context()
    station.GetInputPort("robot.slider_command").FixValue(ctx, np.zeros(9))
    simulator.AdvanceTo(2.5 / FPS)
    rgb = image_to_rgb(station.GetOutputPort("camera0.rgb_image").Eval(ctx)).copy()
    depth = station.GetOutputPort("camera0.depth_image").Eval(ctx).data[:, :, 0].copy()
    z16 = np.where(np.isfinite(depth) & (depth > 0), np.rint(depth / DEPTH_UNIT), 0).astype(np.uint16)
    return rgb, z16, cam


def _intrinsics(cam, coeffs=(0.0, 0.0, 0.0, 0.0, 0.0)):
    intr = rs.intrinsics()
    intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = W, H, cam.fx, cam.fy, cam.cx, cam.cy
    intr.model, intr.coeffs = rs.distortion.inverse_brown_conrady, list(coeffs)
    return intr


class SoftwareD435i:
    """A software RealSense with a depth and a colour sensor at W x H and FPS, the two streams registered
    to each other (identity: the frames are the colour camera's), streaming the given frames until
    ``stop()``, as a camera on USB streams."""

    def __init__(self, rgb, z16, cam, coeffs=(0.0, 0.0, 0.0, 0.0, 0.0)):
        self.device = rs.software_device()
        self._depth_sensor = self.device.add_sensor("Stereo Module")
        self._colour_sensor = self.device.add_sensor("RGB Camera")
        self._profiles = {}
        for sensor, stream, fmt, bpp, uid in (
            (self._depth_sensor, rs.stream.depth, rs.format.z16, 2, 0),
            (self._colour_sensor, rs.stream.color, rs.format.rgb8, 3, 1),
        ):
            vs = rs.video_stream()
            vs.type, vs.index, vs.uid, vs.width, vs.height = stream, 0, uid, W, H
            vs.fps, vs.bpp, vs.fmt, vs.intrinsics = FPS, bpp, fmt, _intrinsics(cam, coeffs)
            self._profiles[stream] = sensor.add_video_stream(vs)
        self._depth_sensor.add_read_only_option(rs.option.depth_units, DEPTH_UNIT)
        identity = rs.extrinsics()
        identity.rotation, identity.translation = [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0]
        self._profiles[rs.stream.depth].register_extrinsics_to(self._profiles[rs.stream.color], identity)
        self.device.create_matcher(rs.matchers.default)
        self.frames = (np.ascontiguousarray(rgb), np.ascontiguousarray(z16))
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._stream, daemon=True)

    def start(self):
        self._thread.start()
        return self

    def _stream(self):
        k = 0
        while not self._stop.is_set():
            rgb, z16 = self.frames
            for sensor, stream, pixels, bpp in (
                (self._depth_sensor, rs.stream.depth, z16, 2),
                (self._colour_sensor, rs.stream.color, rgb, 3),
            ):
                frame = rs.software_video_frame()
                frame.pixels, frame.stride, frame.bpp = pixels, W * bpp, bpp
                frame.timestamp, frame.domain = k * 1000 / FPS, rs.timestamp_domain.hardware_clock
                frame.frame_number, frame.profile = k, self._profiles[stream].as_video_stream_profile()
                if stream == rs.stream.depth:
                    frame.depth_units = DEPTH_UNIT
                sensor.on_video_frame(frame)
            self.sent, k = self.sent + 1, k + 1
            time.sleep(1 / FPS)

    def stop(self):
        self._stop.set()
        self._thread.join(2)


def assert_aligned(depth, z16):
    """``depth`` [m] is ``z16`` (mm) as ``rs.align`` maps it onto the colour of the same camera: each depth
    pixel's square is projected with its own depth and the nearest wins where squares overlap, so a few
    pixels at depth steps take a neighbour's value or none; the rest are the very values."""
    ref = z16 * np.float32(DEPTH_UNIT)
    valid = (depth > 0) & (z16 > 0)
    assert depth.dtype == np.float32 and valid.mean() > 0.95 * (z16 > 0).mean()
    exact = np.abs(depth[valid] - ref[valid]) < 1e-6
    assert exact.mean() > 0.97
    assert np.abs(depth[valid] - ref[valid]).max() <= 0.01  # a neighbour's: the screen's noise, millimetres


@pytest.fixture(scope="module")
def frames():
    return rendered_frames()


def test_the_driver_gives_the_injected_frames_depth_and_intrinsics(frames):
    rgb, z16, cam = frames
    assert (z16 > 0).mean() > 0.9 and len(np.unique(rgb.reshape(-1, 3), axis=0)) > 10  # the screen, the dot
    device = SoftwareD435i(rgb, z16, cam).start()
    driver = RealSenseCamera(width=W, height=H, fps=FPS, device=device.device).start()
    try:
        intr = driver.intrinsics
        assert (intr.width, intr.height) == (W, H) and intr.model == "inverse_brown_conrady"
        given = [cam.fx, cam.fy, cam.cx, cam.cy]
        np.testing.assert_allclose([intr.fx, intr.fy, intr.cx, intr.cy], given, rtol=1e-6)  # float32
        assert intr.depth_scale == pytest.approx(DEPTH_UNIT)
        deadline = time.monotonic() + 5
        while (frame := driver.latest()) is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert frame is not None and driver.status == "ok"
        assert np.array_equal(frame.rgb, rgb)
        assert_aligned(frame.depth, z16)  # through rs.align onto the colour, in metres
    finally:
        driver.stop()
        device.stop()


def test_the_driver_reads_the_device_distortion_and_a_run_adopts_its_intrinsics(frames):
    """The session's scenario camera takes the device's intrinsics (the servo's and the tracker's, in
    OpenCV's convention as the device's); a scenario of another image size is refused."""
    from diagrams.stations.session import Hardware
    from systems.sim_camera import SimCameraConfig

    coeffs = (0.01, -0.02, 0.001, 0.0005, 0.003)
    rgb, z16, cam = frames
    device = SoftwareD435i(rgb, z16, cam, coeffs=coeffs)
    driver = RealSenseCamera(width=W, height=H, fps=FPS, device=device.device).start()
    try:
        np.testing.assert_allclose(driver.intrinsics.coeffs, coeffs, rtol=1e-6)
        config = SimCameraConfig(width=W, height=H)  # fx 615 px and the centre: not this camera's
        adopted = Hardware(None, driver).adopt_intrinsics(config)
        assert adopted["source"] == "device" and adopted["distortion"]["coeffs"] == pytest.approx(coeffs)
        used = config.intrinsics()
        np.testing.assert_allclose([used.fx, used.fy, used.cx, used.cy], [cam.fx, cam.fy, cam.cx, cam.cy])
        with pytest.raises(ValueError, match=f"640 x 480; the camera's frames are {W} x {H}"):
            Hardware(None, driver).adopt_intrinsics(SimCameraConfig())
    finally:
        driver.stop()


def test_a_mode_the_device_lacks_is_refused_naming_those_it_offers(frames):
    device = SoftwareD435i(*frames)
    with pytest.raises(ModeError, match=f"640x480@30.*offers colour and depth at {W}x{H}@{FPS}"):
        RealSenseCamera(width=640, height=480, fps=30, device=device.device).start()


def test_the_hardware_station_exports_its_depth_and_reports_a_stopped_stream(frames, tmp_path):
    """The station's ``camera0.*`` ports carry the SDK's frames; a stream that stops (a pulled cable) turns
    ``hardware.camera_ok`` to 0 while the diagram runs on."""
    from pydrake.systems.analysis import Simulator

    from ckm_drake.images import image_to_rgb
    from ckm_drake.params import RobotParams
    from diagrams.stations.hardware import make_hardware_station
    from hardware_interface.teensy_emulator import PtyEmulator
    from hardware_interface.teensy_link import TeensyLink

    rgb, z16, cam = frames
    emu = PtyEmulator(str(tmp_path / "teensy"))
    server = threading.Thread(target=emu.serve, kwargs={"duration": 20.0}, daemon=True)
    server.start()
    device = SoftwareD435i(rgb, z16, cam).start()
    driver = RealSenseCamera(width=W, height=H, fps=FPS, device=device.device).start()
    link = TeensyLink(emu.link_path, log_path=tmp_path / "link.log")
    try:
        station, _ = make_hardware_station(RobotParams(), link, driver, camera_period=1 / FPS)
        simulator = Simulator(station)
        simulator.set_target_realtime_rate(1.0)
        ctx = simulator.get_mutable_context()
        station.GetInputPort("robot.slider_command").FixValue(ctx, np.zeros(9))
        station.GetInputPort("gripper.valve").FixValue(ctx, [0.0])
        simulator.AdvanceTo(1.0)
        assert np.array_equal(image_to_rgb(station.GetOutputPort("camera0.rgb_image").Eval(ctx)), rgb)
        assert_aligned(station.GetOutputPort("camera0.depth_image").Eval(ctx).data[:, :, 0], z16)
        stamp = station.GetOutputPort("camera0.image_time").Eval(ctx)[0]
        assert 0.8 < stamp <= ctx.get_time() + 1e-9  # a fresh frame, on the diagram's clock
        assert station.GetOutputPort("hardware.camera_ok").Eval(ctx)[0] == 1.0
        device.stop()  # the cable pulled
        simulator.AdvanceTo(2.5)
        assert station.GetOutputPort("hardware.camera_ok").Eval(ctx)[0] == 0.0
    finally:
        link.close()
        driver.stop()
        device.stop()
        emu.stop()
