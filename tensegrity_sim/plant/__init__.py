"""The MuJoCo plant and its control tick: ``mjcf`` (the generated model), ``plant`` (``Plant``),
``tracker`` (the pose tracker's noise and latency), ``runlog`` (the named columns of a run's log)
and ``tick`` (``ClosedLoop``: one control tick, shared by runs, benchmarks and environments)."""
