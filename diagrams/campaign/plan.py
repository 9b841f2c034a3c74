"""A campaign's plan: the scenario variants of its sweeps and one trial per (variant, case, seed), each with a
key that names exactly what it runs (the fully resolved scenario, the case and the seed), so that a rerun
finds the trials it has already finished and a changed scenario never reuses an old result."""

import dataclasses
import hashlib
import itertools
import json

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from diagrams.checks import one_line
from diagrams.experiments import registry


@dataclasses.dataclass(frozen=True)
class Sweep:
    """``--sweep FIELD=V1,V2,...``: a scenario field (dotted path) and the values it takes."""

    field: str
    values: tuple


@dataclasses.dataclass
class TrialSpec:
    """One trial: what a worker needs to run it, and the key it is stored under."""

    key: str
    experiment: str
    variant: dict
    """The swept fields' values of this trial's scenario ({} without sweeps)."""
    case: dict
    """What varies within a variant besides the seed (the experiment's cases): {'points': 42}, say."""
    seed: int
    scenario: object


def parse_sweep(text: str) -> Sweep:
    """``FIELD=V1,V2,...`` (values are YAML scalars: numbers, strings, true/false)."""
    field, sep, values = text.partition("=")
    field = field.strip()
    if not sep or not field or not values.strip():
        raise ValueError(
            f"--sweep {text!r}; allowed: FIELD=V1,V2,... (e.g. plant.spring_rate_scale=0.7,1,1.3)"
        )
    if any(not part.isidentifier() for part in field.split(".")):
        raise ValueError(f"--sweep {text!r}: field {field!r}; allowed: a dotted scenario field, e.g. gain")
    parsed = []
    for raw in values.split(","):
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            value = None
        if value is None or isinstance(value, list | dict):
            raise ValueError(
                f"--sweep {field}={values}: value {raw!r}; allowed: a number, a word or true/false"
            )
        parsed.append(value)
    if len(set(map(repr, parsed))) != len(parsed):
        raise ValueError(f"--sweep {field}={values}: each value once")
    return Sweep(field, tuple(parsed))


def _nested(field: str, value) -> dict:
    tree: dict = {}
    node = tree
    *parents, leaf = field.split(".")
    for name in parents:
        node = node.setdefault(name, {})
    node[leaf] = value
    return tree


def apply_overrides(scenario, overrides: dict, validate) -> object:
    """``scenario`` with each ``field: value`` of ``overrides`` set, checked by ``validate``; ValueError
    naming the --sweep field, its value and what is wrong."""
    for field, value in overrides.items():
        try:
            scenario = yaml_load_typed(
                schema=type(scenario), data=yaml.safe_dump(_nested(field, value)), defaults=scenario
            )
        except Exception as e:  # noqa: BLE001 - unknown fields and wrong types alike
            raise ValueError(f"--sweep {field}={value}: {one_line(e)}") from e
    try:
        validate(scenario)
    except ValueError as e:
        label = ", ".join(f"{k}={v}" for k, v in overrides.items())
        raise ValueError(f"--sweep {label}: {e}" if overrides else str(e)) from None
    return scenario


def trial_key(experiment: str, scenario, case: dict, seed: int) -> str:
    """A short name for exactly this trial: a hash of the experiment, the resolved scenario, case and seed."""
    text = json.dumps([experiment, yaml_dump_typed(scenario), case, seed], sort_keys=True)
    label = "_".join(f"{v}" for v in case.values())
    return f"{experiment}_{label}_s{seed}_{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def make_plan(experiment: str, base, validate, sweeps: list[Sweep], cases: list[dict], trials: int,
              seed: int) -> list[TrialSpec]:  # fmt: skip
    """Every trial of the campaign: the product of the sweeps' values, then the cases, then ``trials``
    seeds (``seed``, ``seed + 1``, ...: the same seeds for every variant, so variants differ by their
    settings, not by their luck). Every variant is checked here, before any trial runs."""
    registry.get(experiment)  # a known experiment
    fields = [s.field for s in sweeps]
    if len(set(fields)) != len(fields):
        raise ValueError(f"--sweep {', '.join(fields)}: each field once")
    specs = []
    for values in itertools.product(*(s.values for s in sweeps)):
        variant = dict(zip(fields, values, strict=True))
        scenario = apply_overrides(base, variant, validate)
        for case in cases:
            for k in range(trials):
                key = trial_key(experiment, scenario, case, seed + k)
                specs.append(TrialSpec(key, experiment, variant, case, seed + k, scenario))
    return specs
