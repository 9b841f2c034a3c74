"""The experiments: each adds its front end, reference or task sequencer, scene and metrics to the shared
runner (``diagrams/runner.py``) and station factory (``diagrams/stations/``)."""
