"""YOLO detector runtime: ONNX models on onnxruntime, Darknet YOLOv4 on OpenCV's dnn module.

A model is run at the input size it was trained at: the image is letterboxed (scaled to fit, padded
with grey 114), the network's output decoded into boxes in input pixels, class-aware non-maximum
suppression applied (cv2.dnn.NMSBoxesBatched), and the boxes mapped back to the original image.

Output layouts decoded:
- ``v8``: (1, 4 + C, N) rows cx, cy, w, h [input px] then C class scores (YOLOv8 / YOLO11 exports);
- ``v5``: (1, N, 5 + C) cx, cy, w, h [input px], objectness, C class scores (YOLOv5 exports);
- ``darknet``: per YOLO layer (N, 5 + C) with cx, cy, w, h as fractions of the input, objectness and
  class scores (what cv2.dnn returns for a Darknet model).
"""

import dataclasses
from pathlib import Path

import cv2
import numpy as np


class ModelError(ValueError):
    """A model file, size or class name that cannot be used."""


@dataclasses.dataclass(frozen=True)
class Detection:
    box: np.ndarray  # (x0, y0, x1, y1) [px] in the original image
    class_id: int
    class_name: str
    score: float

    @property
    def center(self) -> np.ndarray:
        return np.array([(self.box[0] + self.box[2]) / 2, (self.box[1] + self.box[3]) / 2])


@dataclasses.dataclass(frozen=True)
class Letterbox:
    scale: float
    pad: tuple  # (x, y) [px]

    def to_image(self, boxes_xyxy: np.ndarray) -> np.ndarray:
        b = np.asarray(boxes_xyxy, float).copy()
        b[:, [0, 2]] = (b[:, [0, 2]] - self.pad[0]) / self.scale
        b[:, [1, 3]] = (b[:, [1, 3]] - self.pad[1]) / self.scale
        return b


def letterbox(rgb: np.ndarray, size: int) -> tuple[np.ndarray, Letterbox]:
    """Scales an (H, W, 3) image to fit a size x size square, padded with 114; returns it and the map."""
    h, w = rgb.shape[:2]
    scale = min(size / h, size / w)
    nh, nw = int(round(h * scale)), int(round(w * scale))
    resized = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_LINEAR)
    out = np.full((size, size, 3), 114, np.uint8)
    px, py = (size - nw) // 2, (size - nh) // 2
    out[py : py + nh, px : px + nw] = resized
    return out, Letterbox(scale, (px, py))


def load_class_names(path: str | Path) -> list[str]:
    names = [line.strip() for line in Path(path).read_text().splitlines() if line.strip()]
    if not names:
        raise ModelError(f"class names file {path} lists no class")
    return names


def decode(outputs, layout: str, num_classes: int, input_size: int, score_threshold: float):
    """Boxes (K, 4) xyxy [input px], scores (K,) and class ids (K,) above the threshold, before NMS."""
    if layout == "v8":
        pred = np.asarray(outputs[0])[0].T  # (N, 4 + C)
        if pred.shape[1] != 4 + num_classes:
            raise ModelError(
                f"v8 output has {pred.shape[1]} rows; {4 + num_classes} expected for {num_classes} classes"
            )
        boxes, cls_scores = pred[:, :4], pred[:, 4:]
        scores_all = cls_scores
    elif layout in ("v5", "darknet"):
        pred = np.concatenate([np.asarray(o).reshape(-1, np.asarray(o).shape[-1]) for o in outputs], 0)
        if pred.shape[1] != 5 + num_classes:
            raise ModelError(f"{layout} output has {pred.shape[1]} columns; {5 + num_classes} expected")
        boxes = pred[:, :4] * (input_size if layout == "darknet" else 1.0)
        scores_all = pred[:, 5:] * pred[:, 4:5]
    else:
        raise ModelError(f"layout = {layout!r}; allowed: 'v8', 'v5', 'darknet'")
    class_ids = np.argmax(scores_all, 1)
    scores = scores_all[np.arange(len(scores_all)), class_ids]
    keep = scores >= score_threshold
    cxcywh = boxes[keep]
    xyxy = np.concatenate([cxcywh[:, :2] - cxcywh[:, 2:] / 2, cxcywh[:, :2] + cxcywh[:, 2:] / 2], 1)
    return xyxy, scores[keep], class_ids[keep]


def non_max_suppression(boxes_xyxy, scores, class_ids, iou_threshold: float, score_threshold: float):
    """Indices kept by class-aware NMS."""
    if len(boxes_xyxy) == 0:
        return np.zeros(0, int)
    xywh = np.concatenate([boxes_xyxy[:, :2], boxes_xyxy[:, 2:] - boxes_xyxy[:, :2]], 1)
    keep = cv2.dnn.NMSBoxesBatched(
        xywh.tolist(),
        scores.astype(float).tolist(),
        class_ids.astype(int).tolist(),
        score_threshold,
        iou_threshold,
    )
    return np.asarray(keep, int).reshape(-1)


class YoloModel:
    """A loaded YOLO network with its input size, output layout and class names.

    ``path``: a ``.onnx`` file (onnxruntime) or a Darknet ``.cfg`` with its ``.weights`` beside it (or given
    as ``weights``). Errors name the file, the size or the class that cannot be used.
    """

    def __init__(
        self,
        path: str | Path,
        class_names: list[str],
        *,
        input_size: int = 320,
        layout: str | None = None,
        weights: str | Path | None = None,
        score_threshold: float = 0.25,
        iou_threshold: float = 0.45,
    ):
        self.path = Path(path)
        self.class_names = list(class_names)
        self.input_size = int(input_size)
        self.score_threshold = score_threshold
        self.iou_threshold = iou_threshold
        if not self.class_names:
            raise ModelError("class_names is empty")
        if self.input_size <= 0 or self.input_size % 32:
            raise ModelError(f"input_size = {input_size}; allowed: a positive multiple of 32")
        if not self.path.is_file():
            raise ModelError(f"model file {self.path} does not exist")
        if self.path.suffix == ".onnx":
            self.backend = "onnxruntime"
            self._load_onnx()
            self.layout = layout or "v8"
            self._check_onnx_classes()
        elif self.path.suffix == ".cfg":
            self.backend = "cv2.dnn"
            self._load_darknet(Path(weights) if weights else self.path.with_suffix(".weights"))
            self.layout = layout or "darknet"
        else:
            raise ModelError(f"model file {self.path}: allowed types are .onnx and Darknet .cfg (+ .weights)")

    def _load_onnx(self) -> None:
        import onnxruntime as ort

        try:
            self._session = ort.InferenceSession(str(self.path), providers=["CPUExecutionProvider"])
        except Exception as e:
            raise ModelError(f"model file {self.path} is not a loadable ONNX model: {e}") from e
        inp = self._session.get_inputs()[0]
        self._input_name = inp.name
        shape = inp.shape
        if len(shape) != 4:
            raise ModelError(f"model {self.path} input has shape {shape}; expected (1, 3, size, size)")
        if isinstance(shape[1], int) and shape[1] != 3:
            raise ModelError(f"model {self.path} takes {shape[1]} input channels; allowed: 3 (RGB)")
        h, w = shape[2], shape[3]
        if isinstance(h, int) and isinstance(w, int) and (h, w) != (self.input_size, self.input_size):
            raise ModelError(
                f"model {self.path} takes {h} x {w} inputs; input_size = {self.input_size} was asked for "
                "(run a model at the size it was trained at)"
            )

    def _check_onnx_classes(self) -> None:
        """The output's class rows (a static shape) match the class names it is used with."""
        shape = self._session.get_outputs()[0].shape
        width = {"v8": 4, "v5": 5}.get(self.layout)
        axis = 1 if self.layout == "v8" else -1
        if width is None or len(shape) != 3 or not isinstance(shape[axis], int):
            return
        if shape[axis] != width + len(self.class_names):
            raise ModelError(
                f"model {self.path} outputs {shape[axis] - width} classes; it is used with "
                f"{len(self.class_names)} ({', '.join(self.class_names)})"
            )

    def _load_darknet(self, weights: Path) -> None:
        if not weights.is_file():
            raise ModelError(f"Darknet weights {weights} do not exist")
        cfg = self.path.read_text()
        size = _darknet_net_size(cfg)
        if size is not None and size != (self.input_size, self.input_size):
            raise ModelError(
                f"{self.path} is for {size[0]} x {size[1]} inputs; input_size = {self.input_size}"
            )
        try:
            self._net = cv2.dnn.readNetFromDarknet(str(self.path), str(weights))
        except cv2.error as e:
            raise ModelError(f"cannot load Darknet model {self.path} / {weights}: {e}") from e
        self._net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
        self._out_names = self._net.getUnconnectedOutLayersNames()

    def class_id(self, name: str) -> int:
        if name not in self.class_names:
            raise ModelError(f"class {name!r} is not one of the model's classes {self.class_names}")
        return self.class_names.index(name)

    def raw_outputs(self, rgb: np.ndarray):
        """The network's outputs for a letterboxed image, and the letterbox map."""
        boxed, lb = letterbox(np.ascontiguousarray(np.asarray(rgb)[:, :, :3]), self.input_size)
        blob = boxed.astype(np.float32).transpose(2, 0, 1)[None] / 255.0
        if self.backend == "onnxruntime":
            return self._session.run(None, {self._input_name: blob}), lb
        self._net.setInput(blob)
        return self._net.forward(self._out_names), lb

    def detect(self, rgb: np.ndarray) -> list[Detection]:
        """Detections in an (H, W, 3 or 4) uint8 RGB image, best first."""
        outputs, lb = self.raw_outputs(rgb)
        boxes, scores, ids = decode(
            outputs, self.layout, len(self.class_names), self.input_size, self.score_threshold
        )
        keep = non_max_suppression(boxes, scores, ids, self.iou_threshold, self.score_threshold)
        boxes = lb.to_image(boxes[keep]) if len(keep) else np.zeros((0, 4))
        dets = [
            Detection(boxes[k], int(ids[i]), self.class_names[int(ids[i])], float(scores[i]))
            for k, i in enumerate(keep)
        ]
        return sorted(dets, key=lambda d: -d.score)


def _darknet_net_size(cfg: str):
    width = height = None
    in_net = False
    for line in cfg.splitlines():
        line = line.split("#")[0].strip()
        if line.startswith("["):
            in_net = line == "[net]"
            continue
        if in_net and "=" in line:
            key, value = (s.strip() for s in line.split("=", 1))
            if key == "width":
                width = int(value)
            elif key == "height":
                height = int(value)
    return None if width is None or height is None else (width, height)


def tracking_point(detections: list[Detection], class_name: str):
    """Centre [px] and score of the best detection of ``class_name``, or None."""
    best = [d for d in detections if d.class_name == class_name]
    return (best[0].center, best[0].score) if best else None
