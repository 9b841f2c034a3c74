"""Every experiment that ``ckm``, ``ckm campaign`` and ``ckm demo`` know: one line each, the module whose
``EXPERIMENT`` declares it (``diagrams.experiments.base``). ``ckm demo`` runs them in this order."""

import importlib

from diagrams.experiments.base import Experiment

EXPERIMENTS = {
    "heart": "diagrams.experiments.heart",
    "velocity": "diagrams.experiments.velocity",
    "plug": "diagrams.experiments.plug",
}


def names() -> list[str]:
    return list(EXPERIMENTS)


def get(name: str) -> Experiment:
    if name not in EXPERIMENTS:
        raise ValueError(f"experiment {name!r}; allowed: {', '.join(EXPERIMENTS)}")
    return importlib.import_module(EXPERIMENTS[name]).EXPERIMENT
