"""A fixed camera's colour image at its frame rate, rendered again each frame only in the window where the
scene moves (the laser dot on the heart screen); the rest of the frame is what it was."""

import warnings

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import ColorRenderCamera, QueryObject, RenderCameraCore
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageRgba8U


def window_camera(camera: ColorRenderCamera, window) -> ColorRenderCamera:
    """The camera that renders exactly the pixels (x0, y0) to (x1, y1) of ``camera``'s image: the same focal
    lengths, the principal point moved by the window's corner (which must stay inside the window)."""
    core, (x0, y0, x1, y1) = camera.core(), window
    info = core.intrinsics()
    cx, cy = info.center_x() - x0, info.center_y() - y0
    if not (0 < cx < x1 - x0 and 0 < cy < y1 - y0):
        raise ValueError(f"window {list(window)}: must contain the principal point ({cx + x0}, {cy + y0})")
    small = CameraInfo(x1 - x0, y1 - y0, info.focal_x(), info.focal_y(), cx, cy)
    return ColorRenderCamera(
        RenderCameraCore(core.renderer_name(), small, core.clipping(), core.sensor_pose_in_camera_body()),
        camera.show_window(),
    )


class WindowedCamera(LeafSystem):
    """Renders ``camera`` every ``period`` seconds; after the first frame only the ``window`` (x0, y0, x1, y1)
    [px] is rendered again, while every point of ``moving_points`` (world positions of what moves, NaN
    for none) projects inside it by ``margin`` px; otherwise the whole frame. Every ``verify_period``
    seconds the whole frame is rendered and compared: where it differs from the windowed image (something
    moved outside the window) the camera renders whole frames from then on, and warns.

    .. pydrake_system::

        name: WindowedCamera
        input_ports:
        - query_object
        - moving_points
        output_ports:
        - rgb_image
        - image_time
        - full_frames

    The images are those of an RgbdSensor at the same pose (``X_WC``, the camera fixed in the world);
    ``full_frames`` counts the whole frames rendered.
    """

    def __init__(self, camera: ColorRenderCamera, parent_frame_id, X_PC: RigidTransform, period: float,
                 window, num_points: int = 1, margin: float = 8.0, verify_period: float = 1.0):  # fmt: skip
        super().__init__()
        info = camera.core().intrinsics()
        x0, y0, x1, y1 = (int(v) for v in window)
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(info.width(), x1), min(info.height(), y1)
        self._window = (x0, y0, x1, y1)
        self._camera, self._small = camera, window_camera(camera, self._window)
        self._parent, self._X_PC = parent_frame_id, X_PC
        self._X_CP = (X_PC @ camera.core().sensor_pose_in_camera_body()).inverse()
        self._K = np.array([[info.focal_x(), 0, info.center_x()], [0, info.focal_y(), info.center_y()]])
        self._margin, self._verify = margin, verify_period
        self._query = self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self._points = self.DeclareVectorInputPort("moving_points", 3 * num_points)
        self._image = self.DeclareAbstractState(AbstractValue.Make(ImageRgba8U()))
        # time of the frame, time of the last whole-frame check, whole frames rendered, windowing off (1)
        self._clock = self.DeclareDiscreteState([-1.0, -np.inf, 0.0, 0.0])
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("rgb_image", self._image)
        self.DeclareVectorOutputPort(
            "image_time", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._clock).value()[:1]),
            prerequisites_of_calc={self.discrete_state_ticket(self._clock)},
        )  # fmt: skip
        self.DeclareVectorOutputPort(
            "full_frames", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._clock).value()[2:3]),
            prerequisites_of_calc={self.discrete_state_ticket(self._clock)},
        )  # fmt: skip

    def inside(self, p_WP: np.ndarray) -> bool:
        """Whether every point (3k) that is there (not NaN) projects inside the window, margin included."""
        x0, y0, x1, y1 = self._window
        for p in np.asarray(p_WP, float).reshape(-1, 3):
            if not np.isfinite(p).all():
                continue
            p_C = self._X_CP @ p
            if p_C[2] <= 0:
                return False
            u, v = self._K @ (p_C / p_C[2])
            m = self._margin
            if not (x0 + m <= u < x1 - m and y0 + m <= v < y1 - m):
                return False
        return True

    def _update(self, context, state) -> None:
        query = self._query.Eval(context)
        _, checked, full_frames, off = context.get_discrete_state(self._clock).value()
        previous = context.get_abstract_state(self._image).get_value()
        now = context.get_time()
        windowed = previous.width() > 0 and not off and self.inside(self._points.Eval(context))
        if windowed:
            image = ImageRgba8U(previous.width(), previous.height())
            image.mutable_data[:] = previous.data
            x0, y0, x1, y1 = self._window
            patch = query.RenderColorImage(self._small, self._parent, self._X_PC)
            image.mutable_data[y0:y1, x0:x1] = patch.data
            if now - checked >= self._verify - 1e-9:
                full = query.RenderColorImage(self._camera, self._parent, self._X_PC)
                full_frames += 1
                checked = now
                if not np.array_equal(full.data, image.data):
                    off = 1.0
                    warnings.warn(
                        f"{self.get_name()}: the image changed outside the window {list(self._window)} at "
                        f"t = {now:.2f} s; rendering whole frames from now on",
                        stacklevel=1,
                    )
                    image = full
        else:
            image = query.RenderColorImage(self._camera, self._parent, self._X_PC)
            full_frames += 1
            checked = now  # a whole frame: nothing to check against until the next period
        state.get_mutable_abstract_state(self._image).set_value(image)
        state.get_mutable_discrete_state(self._clock).SetFromVector([now, checked, full_frames, off])
