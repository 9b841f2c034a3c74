"""The flight recorder on the Drake side: what a run logs (``recording.py``), the station a log replays
through (``diagrams/stations/replay.py``) and ``ckm replay`` (``replay.py``)."""
