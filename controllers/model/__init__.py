"""The analytic model, numpy only: ``params`` (Table 1, ``Params``), ``tomlio`` and ``checks``
(reading and validating values), ``kinematics`` (Eqs. 1-12), ``statics`` (Eq. 4, tensions),
``dynamics`` (small motions), ``inertia`` (the mass distribution), ``loads`` (gravity and tool
loads), ``equilibrium`` (the loaded equilibrium) and ``linalg`` (closed-form J+, null vector)."""
