"""The socket and plug models, the labelled data set and the detector evaluation."""

import json

import cv2
import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from yolo_stand_in import write_known_boxes_onnx

from ckm_drake.socket_plug import (
    BLADE_SPACING,
    BLADE_THICKNESS,
    HOT_BLADE_WIDTH,
    NEUTRAL_BLADE_WIDTH,
    SocketLook,
    SocketParams,
    plug_parts,
    receptacle_parts,
)
from diagrams.experiments.detector.dataset import (
    DatasetConfig,
    boxes_from_labels,
    build_scene,
    render,
    write_dataset,
)
from diagrams.experiments.detector.evaluation import average_precision, evaluate, iou


def _extent(part):
    size = np.array([part.shape.width(), part.shape.depth(), part.shape.height()])
    centre = part.X.translation()
    return centre - size / 2, centre + size / 2


def test_nema_blades_fit_their_slots_with_the_clearance():
    params = SocketParams(clearance=0.35e-3)
    look = SocketLook()
    parts = {p.name: p for p in receptacle_parts(params, look)}
    blades = {p.name: p for p in plug_parts(params, look)}
    for i, width in enumerate((HOT_BLADE_WIDTH, NEUTRAL_BLADE_WIDTH)):
        lo_b, hi_b = _extent(blades[f"plug_blade{i}"])  # the plug fully in: X_RP = identity
        assert hi_b[1] - lo_b[1] == pytest.approx(width) and hi_b[0] - lo_b[0] == pytest.approx(
            BLADE_THICKNESS
        )
        # the cavity between the side walls (x) and the end walls (y)
        inner_x = (
            _extent(parts[f"receptacle_slot{i}_side-1"])[1][0],
            _extent(parts[f"receptacle_slot{i}_side1"])[0][0],
        )
        inner_y = (
            _extent(parts[f"receptacle_slot{i}_end-1"])[1][1],
            _extent(parts[f"receptacle_slot{i}_end1"])[0][1],
        )
        assert inner_x[0] < lo_b[0] and hi_b[0] < inner_x[1]
        assert inner_y[0] < lo_b[1] and hi_b[1] < inner_y[1]
        assert inner_x[1] - inner_x[0] == pytest.approx(BLADE_THICKNESS + 2 * params.clearance)
        assert inner_y[1] - inner_y[0] == pytest.approx(width + 2 * params.clearance)
        floor = _extent(parts[f"receptacle_slot{i}_floor"])[1][2]
        assert floor < lo_b[2]  # the slot is deeper than the blade is long
    assert abs(_extent(blades["plug_blade1"])[0][0] - _extent(blades["plug_blade0"])[0][0]) == pytest.approx(
        BLADE_SPACING
    )


def test_label_boxes_are_the_visible_extent():
    label = np.zeros((10, 20), np.int32)
    label[2:5, 3:9] = 7  # 18 pixels: too few for a box
    assert boxes_from_labels(label, {7: 0}) == []
    label = np.zeros((100, 200), np.int32)
    label[20:40, 50:110] = 7
    ((c, x, y, w, h),) = boxes_from_labels(label, {7: 1})
    assert (c, x * 200, y * 100, w * 200, h * 100) == (1, 80.0, 30.0, 60.0, 20.0)


def test_a_rendered_socket_box_matches_the_pinhole(tmp_path):
    """Looking straight at a single receptacle from 0.3 m, its labelled box is where and as large as the
    pinhole model puts the 35 x 40 mm receptacle face."""
    rng = np.random.default_rng(0)
    config = DatasetConfig()
    scene = build_scene(rng, config, SocketLook(layout="single"), tmp_path, "t")
    context = scene.diagram.CreateDefaultContext()
    X_WC = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, 0.3])  # +z into the wall
    hidden = [RigidTransform([0, 0, -2.0])] * len(scene.distractors)
    rgb, label = render(scene, context, X_WC, RigidTransform([0, 0, -1.0]), hidden)
    classes = {int(b.index()): 0 for b in scene.receptacle_bodies}
    ((c, x, y, w, h),) = boxes_from_labels(label, classes)
    assert c == 0
    assert x * 640 == pytest.approx(320, abs=2) and y * 480 == pytest.approx(240, abs=2)
    assert w * 640 == pytest.approx(615 * 0.035 / 0.3, rel=0.05)  # the face is 0.3 m away
    assert h * 480 == pytest.approx(615 * 0.040 / 0.3, rel=0.05)
    assert rgb.shape == (480, 640, 3)


def test_the_data_set_is_labelled_and_the_same_seed_gives_the_same_set(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    counts = write_dataset(DatasetConfig(images=6, seed=3, per_scene=3), a)
    write_dataset(DatasetConfig(images=6, seed=3, per_scene=3), b)
    assert counts["images"] == 6 and counts["socket"] >= 3
    names = sorted(p.name for p in (a / "labels" / "train").iterdir())
    assert len(names) == 6
    for name in names:
        assert (a / "labels" / "train" / name).read_text() == (b / "labels" / "train" / name).read_text()
        for row in (a / "labels" / "train" / name).read_text().splitlines():
            cls, *box = row.split()
            assert cls in ("0", "1") and all(0 <= float(v) <= 1 for v in box)
    img_a = cv2.imread(str(a / "images" / "train" / names[0].replace(".txt", ".jpg")))
    img_b = cv2.imread(str(b / "images" / "train" / names[0].replace(".txt", ".jpg")))
    assert np.array_equal(img_a, img_b)
    data = (a / "data.yaml").read_text()
    assert "train: images/train" in data and "0: socket" in data and "1: plug" in data


def test_average_precision_on_known_rankings():
    assert average_precision([0.9, 0.8], [True, True], 2) == pytest.approx(1.0)
    # TP, FP, TP of 2 truths: precision 1 up to recall 0.5, then 2/3 (COCO's 101 recall points)
    assert average_precision([0.9, 0.8, 0.7], [True, False, True], 2) == pytest.approx(
        (51 + 50 * 2 / 3) / 101
    )
    assert average_precision([0.9], [True], 2) == pytest.approx(51 / 101)  # recall stops at 0.5
    assert average_precision([], [], 3) == 0.0
    assert iou(np.array([0, 0, 10, 10]), np.array([5, 0, 15, 10])) == pytest.approx(50 / 150)


def test_evaluation_through_the_runtime_on_known_boxes(tmp_path):
    """A model that always finds the same two boxes, on images whose labels are exactly those boxes (and
    one image with none): AP 1, every centre error 0, the extra image's boxes count as false positives."""
    predictions = [[160.0, 120.0, 40.0, 20.0, 0.9, 0.05], [170.0, 125.0, 30.0, 30.0, 0.1, 0.8]]
    model = write_known_boxes_onnx(tmp_path / "known.onnx", 320, predictions)
    (tmp_path / "images" / "test").mkdir(parents=True)
    (tmp_path / "labels" / "test").mkdir(parents=True)
    for k in range(4):
        cv2.imwrite(
            str(tmp_path / "images" / "test" / f"test_0000_{k:06d}.jpg"), np.zeros((480, 640, 3), np.uint8)
        )
        if k < 3:  # socket [280, 140, 360, 180], plug [310, 140, 370, 200] in the image
            rows = "0 0.5 0.333333 0.125 0.083333\n1 0.53125 0.354167 0.09375 0.125\n"
            (tmp_path / "labels" / "test" / f"test_0000_{k:06d}.txt").write_text(rows)
    f = evaluate(model, tmp_path, "test")
    for name in ("socket", "plug"):
        c = f["classes"][name]
        assert c["truths"] == 3
        assert c["AP50"] == pytest.approx(1.0) and c["AP50_95"] == pytest.approx(1.0)
        assert c["precision"] == pytest.approx(0.75) and c["recall"] == pytest.approx(1.0)
        assert c["centre_error_median_px"] == pytest.approx(0.0, abs=0.01)
    assert f["images"] == 4 and f["latency_ms"]["median"] > 0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["dataset", "--images", "0", "--out", "x"], "argument --images: 0; allowed: 1-100000"),
        (["dataset", "--split", "dev", "--out", "x"], "argument --split: invalid choice: 'dev'"),
        (["dataset", "--out", "/dev/null"], "--out /dev/null: exists and is not a folder"),
        (["dataset", "--images", "3"], "the following arguments are required: --out"),
        (
            ["detector", "eval", "--data", ".", "--model", "/no/model.onnx"],
            "--model /no/model.onnx: no such file",
        ),
        (
            ["detector", "eval", "--data", "/nowhere", "--model", "/etc/hostname"],
            "--data /nowhere: no images/test",
        ),
        (
            ["detector", "eval", "--data", ".", "--threshold", "2"],
            "argument --threshold: 2; allowed: 0 to 1 (a probability)",
        ),
        (["detector", "train"], "argument action: invalid choice: 'train'"),
        (
            ["train-detector", "--data", "d", "--out", "m", "--epochs", "0"],
            "argument --epochs: 0; allowed: 1-2000",
        ),
        (["train-detector", "--data", "/nowhere", "--out", "m"], "--data /nowhere: no data.yaml"),
        (
            ["train-detector", "--data", "d", "--out", "m", "--imgsz", "100"],
            "argument --imgsz: 100; allowed: a multiple of 32 in 64-1280",
        ),
        (["train-detector", "--data", ".", "--out", "m", "--init", "nowhere.pt"], "--init nowhere.pt"),
        (["train-detector", "--data", ".", "--out", "m", "--init", "data.yaml"], "not a .pt weights file"),
    ],
)
def test_detector_commands_refuse_bad_input(run_cli, argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data.yaml").write_text("names: {0: socket, 1: plug}\n")
    status, out, err = run_cli(*argv)
    assert status == 2 and len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "x").exists()


def test_dataset_command_writes_a_labelled_split(run_cli, tmp_path):
    status, out, err = run_cli(
        "dataset", "--images", "3", "--seed", "5", "--split", "val", "--out", tmp_path, "--json"
    )
    assert status == 0, err
    payload = json.loads(out)
    assert payload["images"] == 3 and len(list((tmp_path / "labels" / "val").iterdir())) == 3


def test_shipped_detector_finds_a_rendered_socket(tmp_path):
    """The shipped model in a YoloDetector on rendered scenes: the socket's tracking point lies inside the
    receptacle's projected face, at three distances."""
    from pydrake.systems.analysis import Simulator

    from ckm_drake.images import rgb_to_image
    from ckm_drake.yolo import YoloModel
    from diagrams.experiments.plug.scenario import DEFAULT_MODEL
    from systems.yolo_detector import YoloDetector

    if not DEFAULT_MODEL.exists():
        pytest.skip(f"no shipped model at {DEFAULT_MODEL}")
    meta = json.loads(DEFAULT_MODEL.with_suffix(".json").read_text())
    model = YoloModel(DEFAULT_MODEL, meta["classes"], input_size=meta["input_size"], score_threshold=0.25)
    found = 0
    for k, distance in enumerate((0.2, 0.3, 0.45)):
        rng = np.random.default_rng(100 + k)
        scene = build_scene(rng, DatasetConfig(), SocketLook(layout="single"), tmp_path, f"s{k}")
        context = scene.diagram.CreateDefaultContext()
        X_WC = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.01, -0.005, distance])
        hidden = [RigidTransform([0, 0, -2.0])] * len(scene.distractors)
        rgb, _ = render(scene, context, X_WC, RigidTransform([0, 0, -1.0]), hidden)
        detector = YoloDetector(model, "socket", period=0.1)
        ctx = detector.CreateDefaultContext()
        detector.GetInputPort("rgb_image").FixValue(ctx, rgb_to_image(rgb))
        detector.GetInputPort("image_time").FixValue(ctx, [0.0])
        Simulator(detector, ctx).AdvanceTo(0.15)
        features = detector.GetOutputPort("features").Eval(ctx)
        half_w, half_h = 615 * 0.0175 / distance, 615 * 0.020 / distance  # the 35 x 40 mm face
        u, v = 320 - 615 * 0.01 / distance, 240 - 615 * 0.005 / distance  # its centre in the image
        if features.valid:
            du, dv = np.abs(features.pixels[0] - [u, v])
            assert du < half_w and dv < half_h, (features.pixels, u, v)
            found += 1
    assert found == 3


def test_the_shipped_model_is_the_one_its_metadata_describes():
    from diagrams.experiments.detector.training import sha256
    from diagrams.experiments.plug.scenario import DEFAULT_MODEL

    meta = json.loads(DEFAULT_MODEL.with_suffix(".json").read_text())
    assert sha256(DEFAULT_MODEL) == meta["onnx_sha256"]
    assert sha256(DEFAULT_MODEL.with_suffix(".pt")) == meta["pt_sha256"]  # the weights to fine-tune from
    assert meta["classes"] == ["socket", "plug"] and meta["input_size"] == 320
    held_out = meta["held_out"]["test_seed2_600"]["classes"]
    assert set(held_out) == {"socket", "plug"} and held_out["socket"]["truths"] > 1000


def test_frames_from_a_video_for_labelling(run_cli, tmp_path):
    video = tmp_path / "d435i.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 48))
    for k in range(25):
        writer.write(np.full((48, 64, 3), 10 * k, np.uint8))
    writer.release()
    status, out, err = run_cli(
        "dataset", "--from-video", video, "--every", "10", "--out", tmp_path / "d", "--json"
    )
    assert status == 0, err
    assert json.loads(out)["frames"] == 3  # frames 0, 10 and 20
    assert len(list((tmp_path / "d" / "images" / "unlabelled").glob("*.jpg"))) == 3
    status, _, err = run_cli("dataset", "--from-video", tmp_path / "none.avi", "--out", tmp_path / "e")
    assert status == 2 and "--from-video" in err and "no such file" in err
