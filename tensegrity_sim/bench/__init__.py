"""Benchmarks of ``tensegrity-sim bench``: ``loop`` (the closed loop against bare physics, a
sweep's throughput), ``env`` (an environment step, vectorised environments) and ``render``
(a comparison's default video)."""
