"""Runs and their folders: ``loop`` (``simulate``: a scenario's closed loop), ``metrics`` (the one
metrics implementation), ``health`` (a run's warnings), ``runwriter`` (a run streamed to its
folder), ``results`` (run folders read back), ``batch`` (compare, sweep), ``tables``
(summary.md, sweep.csv) and ``plots`` (the comparison figures)."""
