"""Training the socket/plug detector offline (the optional ``train`` extra: torch and ultralytics).

Never imported at run time: the project runs detectors through its own ONNX runtime (``ckm_drake.yolo``).
This module imports neither pydrake nor the rest of the project, so it also runs from a separate training
environment: ``python -m diagrams.experiments.detector.training --data DIR --out MODEL_DIR``. Training is
from scratch (a model from its yaml, no weight downloads) or, with ``--init``, from an earlier run's
weights (fine-tuning, for example on a user's own labelled images), offline, on the CPU with 2 threads
unless told otherwise; rerunning with the same MODEL_DIR resumes from the last finished epoch. The result
is MODEL_DIR/model.onnx and MODEL_DIR/model.json (classes, input size, the data set's seeds and sizes,
epochs, SHA-256).
"""

import argparse
import hashlib
import json
import os
import shutil
import sys
from pathlib import Path

CLASSES = ("socket", "plug")


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _offline_settings(out: Path) -> None:
    """Ultralytics without a network: no auto-installs, no downloads, a local font for its plots."""
    os.environ["YOLO_OFFLINE"] = "1"
    os.environ["YOLO_AUTOINSTALL"] = "false"
    config = out / "ultralytics_config"
    font = config / "Ultralytics" / "Arial.ttf"
    if not font.exists():
        font.parent.mkdir(parents=True, exist_ok=True)
        import matplotlib

        source = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
        shutil.copy(source, font)
    os.environ["YOLO_CONFIG_DIR"] = str(config)


def data_summary(data: Path) -> dict:
    """Images per split and the seeds the file names carry (``SPLIT_SEED_INDEX.jpg``)."""
    summary = {}
    for split in ("train", "val", "test"):
        folder = data / "images" / split
        names = sorted(folder.glob("*.jpg")) if folder.is_dir() else []
        seeds = sorted({int(p.stem.split("_")[1]) for p in names})
        summary[split] = {"images": len(names), "seeds": seeds}
    return summary


def train(
    data: Path,
    out: Path,
    *,
    epochs: int,
    imgsz: int,
    model: str,
    batch: int,
    threads: int,
    init: Path | None = None,
) -> Path:
    """Trains (or resumes) and exports ONNX; returns MODEL_DIR/model.onnx.

    With ``init`` (a ``weights/*.pt`` of an earlier run of this module: fine-tuning, still no downloads) the
    model starts from those weights instead of from its yaml; the metadata names it and its SHA-256."""
    out.mkdir(parents=True, exist_ok=True)
    _offline_settings(out)
    import torch
    from ultralytics import YOLO

    torch.set_num_threads(threads)
    last = out / "run" / "weights" / "last.pt"
    if last.exists():
        print(f"resuming from {last}", file=sys.stderr)
        YOLO(str(last)).train(resume=True)
    else:
        YOLO(str(init) if init else model).train(
            data=str(data / "data.yaml"),
            epochs=epochs,
            imgsz=imgsz,
            batch=batch,
            workers=min(threads, 2),
            device="cpu",
            project=str(out),
            name="run",
            exist_ok=True,
            pretrained=bool(init),
            # Fine-tuning: a short warm-up, and mosaic off only for the last third (ultralytics' defaults,
            # 3 and 10 epochs, are for long runs from scratch: they would cover all of a 10-epoch fine-tune).
            warmup_epochs=1.0 if init else 3.0,
            close_mosaic=max(1, epochs // 3) if init else 10,
            amp=False,
            plots=False,
            seed=0,
            deterministic=True,
        )
    best = out / "run" / "weights" / "best.pt"
    exported = Path(
        YOLO(str(best)).export(format="onnx", imgsz=imgsz, opset=12, dynamic=False, simplify=True)
    )
    onnx = out / "model.onnx"
    shutil.copy(exported, onnx)
    write_metadata(out, data=data, epochs=epochs, imgsz=imgsz, model=model, init=init)
    return onnx


def write_metadata(
    out: Path, *, data: Path, epochs: int, imgsz: int, model: str, figures=None, init: Path | None = None
) -> Path:
    """MODEL_DIR/model.json: what the model is and what it was trained on (figures added by evaluation)."""
    path = out / "model.json"
    meta = json.loads(path.read_text()) if path.exists() else {}
    if init is not None:
        earlier = init.parent.parent.parent / "model.json"  # MODEL_DIR/run/weights/X.pt -> MODEL_DIR
        meta["initialised_from"] = {
            "weights": init.name,
            "sha256": sha256(init),
            "model": json.loads(earlier.read_text()) if earlier.is_file() else None,
        }
    meta.update(
        {
            "classes": list(CLASSES),
            "input_size": imgsz,
            "layout": "v8",
            "architecture": model,
            "epochs": epochs,
            "data": data_summary(data),
            "onnx_sha256": sha256(out / "model.onnx"),
        }
    )
    if figures is not None:
        meta["held_out"] = figures
    path.write_text(json.dumps(meta, indent=1))
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="ckm train-detector", description=__doc__)
    parser.add_argument("--data", required=True, help="a data set folder from `ckm dataset` (with data.yaml)")
    parser.add_argument("--out", required=True, help="model folder (resumed if it holds a run)")
    parser.add_argument("--epochs", type=int, default=60)
    parser.add_argument("--imgsz", type=int, default=320)
    parser.add_argument("--model", default="yolov8n.yaml", help="an ultralytics model yaml (no weights)")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--init", help="start from an earlier run's MODEL_DIR/run/weights/best.pt (fine-tune)"
    )
    args = parser.parse_args(argv)
    data = Path(args.data)
    if not (data / "data.yaml").is_file():
        print(
            f"ckm train-detector: error: --data {data}: no data.yaml (make one with `ckm dataset`)",
            file=sys.stderr,
        )
        return 2
    if not (1 <= args.epochs <= 2000 and args.imgsz % 32 == 0 and 64 <= args.imgsz <= 1280):
        print(
            "ckm train-detector: error: --epochs 1-2000, --imgsz a multiple of 32 in 64-1280", file=sys.stderr
        )
        return 2
    init = Path(args.init) if args.init else None
    if init is not None and not (init.is_file() and init.suffix == ".pt"):
        print(f"ckm train-detector: error: --init {init}: not a .pt weights file", file=sys.stderr)
        return 2
    onnx = train(
        data,
        Path(args.out),
        epochs=args.epochs,
        imgsz=args.imgsz,
        model=args.model,
        batch=args.batch,
        threads=args.threads,
        init=init,
    )
    print(onnx)
    return 0


if __name__ == "__main__":
    sys.exit(main())
