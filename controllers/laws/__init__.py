"""The control laws and what they are made of, numpy only.

``base`` (the ``Controller`` class), ``registry`` (laws and costs by name), ``settings``
(settings dataclasses: scenario keys, ranges, labels), ``task`` (the task term shared by the
laws), ``units`` (the paper's units), ``costs`` (Eq. 15, the spring energy), ``ik`` (the
h-optimal configuration at a pose) and the laws: ``redundancy`` (Eqs. 13-14), ``limits``
(hard limits, saturation in the null space), ``planned`` (tracking an offline plan),
``shape_lag`` (Eq. 14 steering the small-motion model's true pose) and ``gravity_aware``
(Eq. 14 on the loaded model, a plug-in).
"""
