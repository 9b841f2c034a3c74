"""Trial campaigns: many randomized trials of an experiment, with parameter sweeps, resumable, on local
processes or a Ray cluster (``ckm campaign``)."""
