"""Settings declared once: a dataclass field's default, unit, range or choices beside it (``param``), its help
text in the docstring under it. The range checks (``check``) and ``ckm config``'s commented YAML read them
from there.

    spring_rate: float = param(2000.0, unit="N/m", range=(10.0, 1e6))
    \"\"\"Axial rate of one compression spring between two plates.\"\"\"
"""

import ast
import dataclasses
import functools
import inspect
import math
import textwrap

import numpy as np


def param(default=dataclasses.MISSING, *, factory=None, unit: str = "", range=None, choices=None,
          open_lo: bool = False, note: str = ""):  # fmt: skip
    """A dataclass field with its unit, its allowed ``range`` (lo, hi; ``open_lo``: lo excluded) or
    ``choices``, and a ``note`` on the range (what 0 means, say)."""
    metadata = {"unit": unit, "range": range, "choices": choices, "open_lo": open_lo, "note": note}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def allowed(meta) -> str:
    """The allowed values of a declared field, as its error and its comment say them."""
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    note = f" ({meta['note']})" if meta.get("note") else ""
    if meta.get("choices") is not None:
        return ", ".join(map(repr, meta["choices"])) + note
    if meta.get("range") is None:
        return meta.get("note", "")
    lo, hi = meta["range"]
    if math.isinf(hi):
        return f"a finite number {'>' if meta['open_lo'] else '>='} {lo:g}{unit}{note}"
    return f"{'more than ' if meta['open_lo'] else ''}{lo:g} to {hi:g}{unit}{note}"


def _bad(value, meta) -> bool:
    if meta.get("choices") is not None:
        return value not in meta["choices"]
    if meta.get("range") is None:
        return False
    lo, hi = meta["range"]
    values = np.atleast_1d(np.asarray(value, float))
    if not np.all(np.isfinite(values)):
        return True
    return bool(np.any(values < lo) or np.any(values > hi) or (meta["open_lo"] and np.any(values == lo)))


def check(obj, prefix: str = "") -> None:
    """Every declared field of the dataclass ``obj`` (and of the dataclasses in it) in its range or
    choices, and every number finite; else ValueError naming the field (dotted), its value and what is
    allowed."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            check(value, f"{name}.")
        elif "unit" in f.metadata and _bad(value, f.metadata):
            raise ValueError(f"{name} = {value!r}; allowed: {allowed(f.metadata)}")
        elif isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{name} = {value}; allowed: a finite number")


@functools.cache
def docstrings(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass (the string under each field), by field name."""
    docs = {}
    for klass in reversed(cls.__mro__[:-1]):
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for a, b in zip(body, body[1:], strict=False):
            named = isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name)
            text = isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)
            if named and text and isinstance(b.value.value, str):
                docs[a.target.id] = " ".join(b.value.value.split())
    return docs
