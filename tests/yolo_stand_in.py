"""Stand-in YOLO networks (one 1x1 convolution) in both file formats, for tests and benchmarks.

They have the layouts of real exports, so loading, letterboxing, decoding and NMS run for real. The
random ones' detections mean nothing; :func:`write_known_boxes_onnx` forces the boxes it is given, so that
a test knows what letterbox -> inference -> decode -> NMS -> tracking point must give.
"""

import struct
from pathlib import Path

import numpy as np


def write_stand_in_onnx(path: str | Path, size: int, num_classes: int = 2, seed: int = 0) -> Path:
    """A (1, 3, size, size) -> (1, 4 + C, size^2) ONNX model, YOLOv8's output layout."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    rows = 4 + num_classes
    rng = np.random.default_rng(seed)
    W = numpy_helper.from_array(rng.normal(size=(rows, 3, 1, 1)).astype(np.float32), "W")
    shape = numpy_helper.from_array(np.array([1, rows, -1], np.int64), "shape")
    nodes = [
        helper.make_node("Conv", ["images", "W"], ["c"]),
        helper.make_node("Reshape", ["c", "shape"], ["r"]),
        helper.make_node("Sigmoid", ["r"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes,
        "stand_in",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, size, size])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, rows, size * size])],
        [W, shape],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return Path(path)


def write_stand_in_darknet(cfg_path: str | Path, size: int, num_classes: int = 2, seed: int = 1) -> Path:
    """A Darknet .cfg (one convolution and a YOLO layer of 3 anchors) with its .weights beside it."""
    cfg_path = Path(cfg_path)
    filters = 3 * (5 + num_classes)
    cfg_path.write_text(
        f"[net]\nwidth={size}\nheight={size}\nchannels=3\n\n"
        f"[convolutional]\nfilters={filters}\nsize=1\nstride=1\npad=0\nactivation=linear\n\n"
        f"[yolo]\nmask=0,1,2\nanchors=10,14, 23,27, 37,58\nclasses={num_classes}\nnum=3\n"
    )
    rng = np.random.default_rng(seed)
    with open(cfg_path.with_suffix(".weights"), "wb") as f:
        f.write(struct.pack("<iiiq", 0, 2, 0, 0))  # major, minor, revision, images seen
        f.write(rng.normal(scale=0.1, size=filters).astype(np.float32).tobytes())  # biases
        f.write(rng.normal(scale=0.1, size=filters * 3).astype(np.float32).tobytes())  # weights
    return cfg_path


def write_known_boxes_onnx(path: str | Path, size: int, predictions, channels: int = 3) -> Path:
    """A (1, 3, size, size) -> (1, 4 + C, N) ONNX model (YOLOv8's layout) whose output is ``predictions``
    (N rows of cx, cy, w, h [input px] and C class scores) whatever the image; the image still flows
    through the graph (times zero), so the runtime's input handling is exercised."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    pred = np.asarray(predictions, np.float32).T[None]  # (1, 4 + C, N)
    rows, n = pred.shape[1:]
    inits = [
        numpy_helper.from_array(pred, "pred"),
        numpy_helper.from_array(np.zeros(1, np.float32), "zero"),
        numpy_helper.from_array(np.array([1, rows, n], np.int64), "shape"),
    ]
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["m"], keepdims=1),
        helper.make_node("Mul", ["m", "zero"], ["z"]),
        helper.make_node("Add", ["z", "pred"], ["s"]),
        helper.make_node("Reshape", ["s", "shape"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes,
        "known_boxes",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, channels, size, size])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, rows, n])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return Path(path)
