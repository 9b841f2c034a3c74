"""Solutions worth keeping between processes, on disk by their problem and the code that solves them.

The plug experiment's start (inverse kinematics searched centimetre by centimetre towards the socket) takes
a minute or two on a slow machine, in every ``ckm plug``, demo, notebook and test process. Each entry is one
JSON file named by a hash of its key and of the source of ``ckm_drake`` and ``diagrams`` (any change to the
code that could change the solution makes a new entry), under ``$CKM_DRAKE_CACHE``, else
``$XDG_CACHE_HOME/ckm-drake``, else ``~/.cache/ckm-drake``. A missing, unreadable or unwritable cache only
means solving again.
"""

import contextlib
import functools
import hashlib
import json
import os
from pathlib import Path

_PACKAGES = ("ckm_drake", "diagrams")


def cache_dir() -> Path:
    if os.environ.get("CKM_DRAKE_CACHE"):
        return Path(os.environ["CKM_DRAKE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "ckm-drake"


@functools.cache
def code_digest() -> str:
    """A hash of every Python source file of the packages that compute what is cached."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for package in _PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _path(name: str, key: str) -> Path:
    digest = hashlib.sha256(f"{code_digest()}\0{key}".encode()).hexdigest()[:24]
    return cache_dir() / f"{name}-{digest}.json"


def load(name: str, key: str):
    """The value stored for ``key``, or None."""
    try:
        entry = json.loads(_path(name, key).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(entry, dict) or entry.get("key") != key or entry.get("code") != code_digest():
        return None
    return entry.get("value")


def store(name: str, key: str, value) -> None:
    """Stores a JSON-able ``value`` for ``key`` (atomically: a reader sees the whole file or none)."""
    path = _path(name, key)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps({"key": key, "code": code_digest(), "value": value}))
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()
