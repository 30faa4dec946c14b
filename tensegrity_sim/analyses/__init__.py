"""Analyses of the robot and the plant: ``validate`` (statics), ``validate_dynamics``,
``validate_gravity`` (the plant against the analytic model), ``workspace`` and
``workspace_figures`` (the reachable workspace about the RCM), ``compliance`` (compliance maps)
and ``study`` (the redundancy study)."""
