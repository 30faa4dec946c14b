"""Scenario files to frozen values: ``scenario`` (``Scenario``, ``load_scenario``), ``sections``
(the plain sections), ``files`` (``extends`` and ``--set`` overrides on plain data), ``path``
(RCM paths and references) and ``reachability`` (single poses, joint margins, the path check).

Numpy and the analytic model only: nothing here imports MuJoCo."""
