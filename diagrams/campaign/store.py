"""A campaign's results on disk: one JSON file per trial under ``DIR/trials/``, written whole (a temporary
file renamed over it) the moment the trial's result reaches the driver, so an interrupted campaign keeps
every finished trial. Only the driver writes; workers return their records."""

import json
from pathlib import Path

from diagrams.runner import write_json


class TrialStore:
    def __init__(self, out_dir: str | Path):
        self.folder = Path(out_dir) / "trials"

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def put(self, record: dict) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        write_json(self.path(record["key"]), record)

    def get(self, key: str) -> dict | None:
        """The stored record of ``key``, or None (also for a file that cannot be read: it is run again)."""
        try:
            record = json.loads(self.path(key).read_text())
        except (OSError, ValueError):
            return None
        return record if record.get("key") == key else None

    def finished(self, keys) -> dict[str, dict]:
        """The stored records among ``keys`` whose trial ran to its end (an error is not a result: a rerun
        tries those again)."""
        records = {key: self.get(key) for key in keys}
        return {k: r for k, r in records.items() if r is not None and r.get("status") == "done"}
