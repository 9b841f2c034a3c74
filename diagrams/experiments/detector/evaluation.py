"""`ckm detector eval`: a detector's figures on a labelled split, through the project's own runtime.

Per class: AP50 and AP50-95 (COCO's all-point interpolation over 101 recall points, IoU thresholds 0.50 to
0.95 by 0.05, detections of every score), precision and recall at the operating score threshold (IoU 0.5),
and the box-centre error of the matched detections there (median, p90, px). Latency: the whole
``YoloModel.detect`` call (letterbox, onnxruntime, decode, NMS) per 640 x 480 frame, median and p99.
"""

import time
from pathlib import Path

import cv2
import numpy as np

from ckm_drake.yolo import YoloModel
from diagrams.experiments.detector import CLASSES

IOU_THRESHOLDS = np.round(np.arange(0.5, 0.96, 0.05), 2)


def read_labels(path: Path, width: int, height: int) -> list[tuple[int, np.ndarray]]:
    """YOLO txt rows as (class, xyxy [px])."""
    rows = []
    if path.exists():
        for line in path.read_text().split("\n"):
            if line.strip():
                c, x, y, w, h = (float(v) for v in line.split())
                rows.append(
                    (
                        int(c),
                        np.array(
                            [
                                (x - w / 2) * width,
                                (y - h / 2) * height,
                                (x + w / 2) * width,
                                (y + h / 2) * height,
                            ]
                        ),
                    )
                )
    return rows


def iou(a: np.ndarray, b: np.ndarray) -> float:
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[2], b[2]), min(a[3], b[3])
    inter = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def average_precision(scores, matched, num_truth: int) -> float:
    """COCO's 101-point interpolated AP from every detection's score and whether it matched a truth box."""
    if num_truth == 0:
        return float("nan")
    order = np.argsort(-np.asarray(scores, float), kind="stable")
    tp = np.asarray(matched, float)[order]
    if not len(tp):
        return 0.0
    tp_cum, fp_cum = np.cumsum(tp), np.cumsum(1 - tp)
    recall = tp_cum / num_truth
    precision = tp_cum / np.maximum(tp_cum + fp_cum, 1e-12)
    precision = np.maximum.accumulate(precision[::-1])[::-1]  # the precision envelope
    grid = np.linspace(0, 1, 101)
    k = np.searchsorted(recall, grid, side="left")
    return float(np.mean([precision[i] if i < len(precision) else 0.0 for i in k]))


def match(dets, truths, threshold: float):
    """Greedy matching by score: (matched flags of the detections, index of the truth each matched)."""
    used, flags, which = set(), [], []
    for d in dets:
        best, best_iou = None, threshold
        for j, t in enumerate(truths):
            if j not in used:
                v = iou(d, t)
                if v >= best_iou:
                    best, best_iou = j, v
        flags.append(best is not None)
        which.append(best)
        if best is not None:
            used.add(best)
    return flags, which


def _new_stats() -> dict:
    return {
        "scores": {t: [] for t in IOU_THRESHOLDS},
        "matched": {t: [] for t in IOU_THRESHOLDS},
        "truths": 0,
        "tp": 0,
        "fp": 0,
        "centre_errors": [],
    }


def check_dataset(data: Path, split: str, classes) -> list[Path]:
    """The split's images, each readable, with labels of the model's classes; ValueError naming the first
    file, line or name that does not fit (before any figure is computed)."""
    meta = data / "data.yaml"
    if meta.is_file():
        import yaml

        try:
            names = yaml.safe_load(meta.read_text()).get("names")
        except (yaml.YAMLError, AttributeError) as e:
            raise ValueError(
                f"--data {data}: data.yaml is not a YOLO data set's ({' '.join(str(e).split())})"
            ) from None
        names = list(names.values()) if isinstance(names, dict) else names
        if list(names or []) != list(classes):
            raise ValueError(
                f"--data {data}: data.yaml names {names}; allowed: the model's classes {list(classes)}"
            )
    images = sorted((data / "images" / split).glob("*.jpg"))
    if not images:
        raise ValueError(f"--data {data}: no images in images/{split}")
    labels = data / "labels" / split
    if not any(labels.glob("*.txt")):
        raise ValueError(f"--data {data}: no labels in labels/{split} (YOLO txt, one file per image)")
    for path in sorted(labels.glob("*.txt")):
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                c, *xywh = (float(v) for v in line.split())
            except ValueError:
                c, xywh = -1.0, []
            if (
                len(xywh) != 4
                or c != int(c)
                or not 0 <= c < len(classes)
                or not all(0 <= v <= 1 for v in xywh)
            ):
                raise ValueError(
                    f"--data {data}: {path.name}:{k}: {line.strip()!r}; allowed: CLASS X Y W H with "
                    f"CLASS 0-{len(classes) - 1} ({', '.join(classes)}) and X Y W H in [0, 1]"
                )
    for path in images:
        if cv2.imread(str(path)) is None:
            raise ValueError(f"--data {data}: {path.relative_to(data)} is not a readable image")
    return images


def evaluate(model_path: Path, data: Path, split: str = "test", *, classes=CLASSES, input_size=320,
             score_threshold: float = 0.25, limit: int | None = None, progress=None) -> dict:  # fmt: skip
    images = check_dataset(data, split, classes)[:limit]
    model = YoloModel(model_path, list(classes), input_size=input_size, score_threshold=0.001)
    per_class = {c: _new_stats() for c in range(len(classes))}
    latency = []
    for n, path in enumerate(images, 1):
        bgr = cv2.imread(str(path))
        rgb = np.ascontiguousarray(bgr[:, :, ::-1])
        t0 = time.perf_counter()
        dets = model.detect(rgb)
        latency.append(time.perf_counter() - t0)
        truths = read_labels(data / "labels" / split / f"{path.stem}.txt", rgb.shape[1], rgb.shape[0])
        for c, stats in per_class.items():
            boxes_t = [b for k, b in truths if k == c]
            mine = [d for d in dets if d.class_id == c]  # best first
            stats["truths"] += len(boxes_t)
            for t in IOU_THRESHOLDS:
                flags, _ = match([d.box for d in mine], boxes_t, t)
                stats["scores"][t] += [d.score for d in mine]
                stats["matched"][t] += flags
            operating = [d for d in mine if d.score >= score_threshold]
            flags, which = match([d.box for d in operating], boxes_t, 0.5)
            stats["tp"] += sum(flags)
            stats["fp"] += len(flags) - sum(flags)
            for d, j in zip(operating, which, strict=True):
                if j is not None:
                    b = boxes_t[j]
                    stats["centre_errors"].append(
                        float(np.linalg.norm(d.center - [(b[0] + b[2]) / 2, (b[1] + b[3]) / 2]))
                    )
        if progress:
            progress(f"eval {split}: {n}/{len(images)}")
    figures = {"split": split, "images": len(images), "score_threshold": score_threshold, "classes": {}}
    for c, stats in per_class.items():
        aps = [
            average_precision(stats["scores"][t], stats["matched"][t], stats["truths"])
            for t in IOU_THRESHOLDS
        ]
        e = np.array(stats["centre_errors"])
        figures["classes"][classes[c]] = {
            "truths": stats["truths"],
            "AP50": aps[0],
            "AP50_95": float(np.mean(aps)),
            "precision": stats["tp"] / max(stats["tp"] + stats["fp"], 1),
            "recall": stats["tp"] / max(stats["truths"], 1),
            "centre_error_median_px": float(np.median(e)) if len(e) else None,
            "centre_error_p90_px": float(np.percentile(e, 90)) if len(e) else None,
        }
    lat = np.array(latency[1:] or latency) * 1000  # the first call warms the session up
    figures["latency_ms"] = {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99))}
    return figures


def format_figures(f: dict) -> str:
    header = (
        f"{'class':8s} {'truths':>6s} {'AP50':>6s} {'AP50-95':>8s} {'P':>6s} {'R':>6s} {'centre px':>18s}"
    )
    lines = [
        f"detector on {f['images']} {f['split']} images (score threshold {f['score_threshold']})",
        header,
    ]
    for name, c in f["classes"].items():
        med, p90 = c["centre_error_median_px"], c["centre_error_p90_px"]
        centre = f"{med:.2f} / {p90:.2f}" if med is not None else "-"
        lines.append(f"{name:8s} {c['truths']:6d} {c['AP50']:6.3f} {c['AP50_95']:8.3f} {c['precision']:6.3f} "
                     f"{c['recall']:6.3f} {centre:>18s}")  # fmt: skip
    lat = f["latency_ms"]
    lines.append(f"latency per 640 x 480 frame: {lat['median']:.1f} ms median, {lat['p99']:.1f} ms p99")
    lines.append("centre px: the box-centre error of the matched detections, median / p90")
    return "\n".join(lines)
