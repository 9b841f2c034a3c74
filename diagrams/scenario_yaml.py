"""Scenarios from YAML: an experiment's defaults, updated from a file and then from text."""

from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

from diagrams.checks import one_line


def load_typed(schema, path: str | Path | None = None, text: str | None = None):
    """``schema()`` updated from the YAML file ``path`` and then from the YAML ``text`` (either may be None).
    Raises ValueError with one line naming the option (--scenario, --scenario-text) and what is wrong."""
    scenario = schema()
    for option, kwargs in (("--scenario", {"filename": path}), ("--scenario-text", {"data": text})):
        if not next(iter(kwargs.values())):
            continue
        try:
            scenario = yaml_load_typed(
                schema=schema, defaults=scenario, **{k: str(v) for k, v in kwargs.items()}
            )
        except Exception as e:  # noqa: BLE001 - YAML syntax, unknown fields and wrong types alike
            raise ValueError(f"{option}: {one_line(e)}") from e
    return scenario
