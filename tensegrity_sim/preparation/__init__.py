"""Plant-side work a law needs before a run: ``registry`` (``register_preparation``,
``prepare``), ``global_plan`` (global redundancy resolution by dynamic programming) and
``loaded`` (the gravity-aware law's preparation and the loaded start).

Beside ``plant``: neither imports the other."""
