"""Compiled MuJoCo models kept per process: a batch's worker compiles each plant once.

A sweep's points that change only controller keys run the same plant. The MJCF text
(``mjcf.robot_xml``, itself kept per process) is everything that makes the plant (robot,
physics options, masses, load), so it is the key: a sweep over a plant key compiles each new
plant, and no two plants that differ share a model.
"""

from __future__ import annotations

import copy
import functools

import mujoco

__all__ = ["compiled_model"]


def compiled_model(xml: str) -> mujoco.MjModel:
    """The MjModel of an MJCF text: a copy of the one compiled for that text in this process.

    Each caller gets its own copy (``mj_copyModel``, about a quarter of a compile), equal to a
    fresh compile field for field: analyses change their plant's model (time step, gravity,
    solimp) and must not change another plant's.
    """
    return copy.copy(_compiled(xml))


@functools.lru_cache(maxsize=8)
def _compiled(xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(xml)
