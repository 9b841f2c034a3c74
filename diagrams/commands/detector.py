"""``ckm dataset``, ``ckm detector eval`` and ``ckm train-detector``: the socket/plug detector's data set,
figures and training (``diagrams/experiments/detector``)."""

import sys
from pathlib import Path

from diagrams.checks import existing_file, writable_dir
from diagrams.commands.common import emit, json_file
from diagrams.experiments.plug.scenario import DEFAULT_MODEL
from diagrams.options import add_json, input_size, integer, probability

SPLITS = ["train", "val", "test"]


def dataset(args) -> None:
    from diagrams.experiments.detector.dataset import (
        DatasetConfig,
        frames_for_labelling,
        main_progress,
        write_dataset,
    )

    if args.from_video is None and args.every is not None:
        raise ValueError(f"--every {args.every}: goes with --from-video")
    if args.from_video is not None:
        for option in ("images", "seed", "split"):
            if getattr(args, option) is not None:
                raise ValueError(f"--{option}: not with --from-video (it renders no image)")
        source = Path(args.from_video)
        if not source.exists():
            raise ValueError(f"--from-video {args.from_video}: no such file or folder")
        out = writable_dir("--out", args.out)
        every = args.every or 10
        n = frames_for_labelling(source, out, every=every, progress=None if args.json else main_progress)
        if not args.json:
            print(file=sys.stderr)
        text = f"wrote {n} frames to {out}/images/unlabelled for labelling (YOLO txt in labels/unlabelled)"
        emit(args, {"frames": n, "out": str(out)}, text)
        return
    out = writable_dir("--out", args.out)
    split = args.split or "train"
    config = DatasetConfig(images=args.images or 100, seed=args.seed or 0, split=split)
    counts = write_dataset(config, out, None if args.json else main_progress)
    if not args.json:
        print(file=sys.stderr)
    text = (
        f"wrote {counts['images']} {split} images to {out}/images/{split} "
        f"({counts['socket']} socket and {counts['plug']} plug boxes; plug in {counts['plugged']}, loose in "
        f"{counts['loose']}, absent from {counts['absent']}) and {out}/data.yaml"
    )
    emit(args, {"split": split, "out": str(out), **counts}, text)


def evaluate(args) -> None:
    from diagrams.experiments.detector import model_meta
    from diagrams.experiments.detector.evaluation import evaluate, format_figures
    from diagrams.runner import write_json

    model = existing_file("--model", args.model)
    classes, trained_size = model_meta(model)
    size = args.input_size or trained_size or 320
    data = Path(args.data)
    if not (data / "images" / args.split).is_dir():
        raise ValueError(f"--data {args.data}: no images/{args.split} folder (make one with `ckm dataset`)")
    path = json_file(args)
    figures = evaluate(
        model, data, args.split, classes=classes, input_size=size, score_threshold=args.threshold
    )
    figures["model"] = str(model)
    if path:
        write_json(Path(path), figures)
    emit(args, figures, format_figures(figures))


def train(args) -> None:
    from diagrams.experiments.detector import training

    if not (Path(args.data) / "data.yaml").is_file():
        raise ValueError(f"--data {args.data}: no data.yaml (make one with `ckm dataset`)")
    writable_dir("--out", args.out)
    if args.init is not None:
        existing_file("--init", args.init)
        if not args.init.endswith(".pt"):
            raise ValueError(
                f"--init {args.init}: not a .pt weights file (an earlier run's run/weights/best.pt)"
            )
    try:
        import torch  # noqa: F401
        import ultralytics  # noqa: F401
    except ImportError as e:
        raise ValueError(
            f"training needs the optional extra: pip install -e '.[train]' ({e.name} is missing)"
        ) from e
    command = [
        "--data",
        args.data,
        "--out",
        args.out,
        "--epochs",
        str(args.epochs),
        "--imgsz",
        str(args.imgsz),
    ]
    status = training.main(command + (["--init", args.init] if args.init else []))
    if status:
        raise RuntimeError(f"training stopped with status {status}")


def register(sub) -> None:
    help_text = (
        "labelled socket/plug images from the simulated D435i (YOLO txt), or a video's frames to label"
    )
    p = sub.add_parser("dataset", help=help_text, description=help_text)
    add_json(p, False)
    p.add_argument("--images", type=integer(1, 100_000), help="how many images (default 100)")
    p.add_argument("--seed", type=integer(0, 2**31 - 1), help="the set's seed (default 0)")
    p.add_argument("--out", required=True, help="the data set's folder (images/, labels/, data.yaml)")
    p.add_argument("--split", choices=SPLITS, help="the split to render (default train)")
    p.add_argument(
        "--from-video",
        dest="from_video",
        help="instead of rendering: a video file's frames (or a folder's images) to label, e.g. a D435i's",
    )
    p.add_argument(
        "--every", type=integer(1, 10_000), help="with --from-video: every N-th frame (default 10)"
    )
    p.set_defaults(func=dataset)

    help_text = "detector figures on a labelled split (`ckm detector eval`)"
    p = sub.add_parser("detector", help=help_text, description=help_text)
    add_json(p, True)
    p.add_argument("action", choices=["eval"])
    p.add_argument("--data", required=True, help="a data set folder from `ckm dataset`")
    p.add_argument("--split", choices=SPLITS, default="test")
    p.add_argument(
        "--model", default=str(DEFAULT_MODEL), help="an ONNX YOLO model (default: the shipped one)"
    )
    p.add_argument(
        "--input-size", dest="input_size", type=input_size, help="default: the model's (model.json)"
    )
    p.add_argument("--threshold", type=probability, default=0.25, help="operating score threshold")
    p.set_defaults(func=evaluate)

    help_text = "train the socket/plug detector (needs the 'train' extra)"
    p = sub.add_parser("train-detector", help=help_text, description=help_text)
    p.add_argument(
        "--data", required=True, help="a data set folder from `ckm dataset` (train and val splits)"
    )
    p.add_argument("--out", required=True, help="the model folder; a rerun resumes from its last epoch")
    p.add_argument("--epochs", type=integer(1, 2000), default=60)
    p.add_argument("--imgsz", type=input_size, default=320, help="network input size, a multiple of 32")
    p.add_argument("--init", help="fine-tune from an earlier run's MODEL_DIR/run/weights/best.pt")
    p.set_defaults(func=train)
