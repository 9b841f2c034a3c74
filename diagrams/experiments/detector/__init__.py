"""The socket/plug detector: its data set from the simulated D435i, its training and its evaluation.

This package's own module imports nothing heavy: ``training`` runs from an environment without pydrake.
"""

import json
from pathlib import Path

CLASSES = ("socket", "plug")
"""The data set's classes, in label order."""


def model_meta(model: str | Path) -> tuple[list[str], int | None]:
    """The classes and input size in the ``model.json`` beside an ONNX model; the data set's classes and no
    size where there is none. ValueError naming the file where it holds no class list."""
    meta = Path(model).with_suffix(".json")
    if not meta.is_file():
        return list(CLASSES), None
    try:
        data = json.loads(meta.read_text())
        return list(data["classes"]), data.get("input_size")
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"model {model}: {meta.name} holds no class list ({e})") from None
