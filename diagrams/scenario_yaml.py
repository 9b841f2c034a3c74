"""Scenarios from YAML: an experiment's defaults, updated from a file and then from text."""

from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from diagrams.checks import one_line


class _UniqueKeys(yaml.SafeLoader):
    """YAML that names a key twice in one mapping is refused (the last one would win silently)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                mark = key_node.start_mark
                raise ValueError(f"{key}: given twice (line {mark.line + 1}); allowed: each key once")
            seen.add(key)
        return super().construct_mapping(node, deep)


def check_unique_keys(option: str, text: str) -> None:
    try:
        yaml.load(text, Loader=_UniqueKeys)  # noqa: S506 - a SafeLoader
    except ValueError as e:
        raise ValueError(f"{option}: {e}") from None
    except yaml.YAMLError:
        pass  # the typed loader names the syntax error


def load_typed(schema, path: str | Path | None = None, text: str | None = None):
    """``schema()`` updated from the YAML file ``path`` and then from the YAML ``text`` (either may be None).
    Raises ValueError with one line naming the option (--scenario, --scenario-text) and what is wrong."""
    scenario = schema()
    if path:
        check_unique_keys("--scenario", Path(path).read_text())
    if text:
        check_unique_keys("--scenario-text", text)
    for option, kwargs in (("--scenario", {"filename": path}), ("--scenario-text", {"data": text})):
        if not next(iter(kwargs.values())):
            continue
        try:
            scenario = yaml_load_typed(
                schema=schema, defaults=scenario, **{k: str(v) for k, v in kwargs.items()}
            )
        except Exception as e:  # noqa: BLE001 - YAML syntax, unknown fields and wrong types alike
            where = _failing_field(schema, scenario, path, text if option == "--scenario-text" else None)
            raise ValueError(f"{option}: {where}{one_line(e)}") from e
    return scenario


def _failing_field(schema, defaults, path, text) -> str:
    """'FIELD: ' for the first field (dotted, as deep as it goes) whose value alone fails to load, so that
    an error such as a float's parse names it; '' where none does alone (YAML syntax, say)."""
    try:
        data = yaml.safe_load(text if text is not None else Path(path).read_text())
    except Exception:  # noqa: BLE001 - the loader's own message says what is wrong
        return ""

    def fails(tree) -> bool:
        try:
            yaml_load_typed(schema=schema, defaults=defaults, data=yaml.safe_dump(tree))
        except Exception:  # noqa: BLE001
            return True
        return False

    def search(value, nest) -> str:
        if not isinstance(value, dict):
            return ""
        for key, item in value.items():
            if fails(nest({key: item})):
                deeper = search(item, lambda tree, key=key: nest({key: tree}))
                return f"{key}.{deeper}" if deeper else f"{key}"
        return ""

    found = search(data, lambda tree: tree)
    return f"{found}: " if found else ""
