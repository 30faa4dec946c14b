"""Setting up the panels: one per run, with its replay model, camera and overlay geometry (no GL).

The camera is one of the scene's named cameras (``front``, ``close``) or a front view framed in
code (``FIT``) to the mechanism, path and RCM over the runs; overlay widths are given in pixels,
so each panel knows its metres per pixel in the plane of the RCM.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tensegrity_sim.plant.layout import cable_tendons
from tensegrity_sim.render.overlays import (
    AXIS_BEYOND,
    SHIFT_REF,
    SHIFT_TRACE,
    Panel,
    decimate,
    towards,
    xz,
)
from tensegrity_sim.render.replay import (
    RenderError,
    Run,
    load_run,
    replay_model,
    set_replay_state,
)

__all__ = ["FIT", "hide_tool_stub", "make_panels"]

_MAX_TRACE = 600  # most trace segments per panel (a 150 s run logs 37 500 rows)


def _name2id(model, kind: str, name: str) -> int:
    import mujoco

    return mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind}"), name)


def _camera_names(model) -> list[str]:
    return [model.camera(i).name for i in range(model.ncam)]


FIT = "fit"
"""Camera name for a view computed in code: front-on, framing the runs' mechanism, path and RCM."""
_FIT_MARGIN = 0.06  # of the framed extent, each side
_FIT_TOP = 0.22  # extra room above (of the extent) for the caption [-]


def hide_tool_stub(model) -> None:
    """Hide the model's tool stub (group 5 is not drawn by default).

    The stub lies along the platform normal, the tool only in the ``normal`` convention; the
    overlays draw the convention's tool axis instead.
    """
    for kind, name in (("GEOM", "tool"), ("SITE", "tool_tip")):
        i = _name2id(model, kind, name)
        if i >= 0:
            getattr(model, f"{kind.lower()}_group")[i] = 5


def _prepare_model(run: Run) -> tuple[Any, Any]:
    """The run's replay model and data (tool stub hidden), checked against states.npy."""
    import mujoco

    model = replay_model(run.scenario)
    if run.states.shape[1] != 1 + model.nq:
        raise RenderError(
            f"{run.folder / 'states.npy'}: rows of {run.states.shape[1]} values; the model "
            f"needs 1 + nq = {1 + model.nq} (t, qpos): written by a different model version"
        )
    hide_tool_stub(model)
    data = mujoco.MjData(model)
    set_replay_state(model, data, run.states[0])
    return model, data


def _extent(run: Run, model, data, samples: int = 24) -> np.ndarray:
    """Bounding box [[xmin, zmin], [xmax, zmax]] [m] of what is drawn over the run."""
    import mujoco

    from tensegrity_sim.config.path import pose_from_rcm, tool_axis

    G = mujoco.mjtGeom
    shown = [
        g
        for g in range(model.ngeom)
        if model.geom_type[g] != G.mjGEOM_PLANE and model.geom_group[g] <= 2
    ]
    pts = []
    for i in np.unique(np.linspace(0, len(run.states) - 1, samples).round().astype(int)):
        set_replay_state(model, data, run.states[i])
        for g in shown:
            sz = model.geom_size[g]
            t = model.geom_type[g]
            if t == G.mjGEOM_BOX:
                half = sz
            elif t in (G.mjGEOM_CAPSULE, G.mjGEOM_CYLINDER):
                half = np.array([sz[0], sz[0], sz[1] + sz[0]])
            else:
                half = np.full(3, sz[0])
            reach = np.abs(data.geom_xmat[g].reshape(3, 3)) @ half
            pts += [data.geom_xpos[g] - reach, data.geom_xpos[g] + reach]
    set_replay_state(model, data, run.states[0])
    body_xz = np.array(pts)[:, [0, 2]]
    path, s = run.scenario.path, run.series
    rp = path.points(5e-3)
    ref = pose_from_rcm(rp[:, 0], rp[:, 1], path.rcm, path.convention)[:, :2]
    tips = np.stack([s["x"], s["y"]], -1) + (s["R0_ref"] + AXIS_BEYOND)[:, None] * tool_axis(
        s["phi"], path.convention
    )
    allpts = np.concatenate([body_xz, ref, tips, [path.rcm]])
    return np.stack([allpts.min(0), allpts.max(0)])


def _fit_camera(box: np.ndarray, size: tuple[int, int], fovy_deg: float):
    """A free camera looking along +y (like ``front``) that frames box [m] in size [px]."""
    import mujoco

    (x0, z0), (x1, z1) = box
    ext = max(x1 - x0, z1 - z0)
    x0, x1 = x0 - _FIT_MARGIN * ext, x1 + _FIT_MARGIN * ext
    z0, z1 = z0 - _FIT_MARGIN * ext, z1 + (_FIT_MARGIN + _FIT_TOP) * ext
    tan = math.tan(math.radians(fovy_deg) / 2)
    aspect = size[0] / size[1]
    dist = max(0.5 * (z1 - z0) / tan, 0.5 * (x1 - x0) / (tan * aspect))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [0.5 * (x0 + x1), 0.0, 0.5 * (z0 + z1)]
    cam.distance = dist
    cam.azimuth, cam.elevation = 90.0, 0.0  # forward = (0, 1, 0): the front camera's axis
    return cam


def make_panels(runs: Sequence[tuple[str | None, Path]], size: tuple[int, int], camera: str,
                shadows: bool) -> list[Panel]:  # fmt: skip
    """Load the runs and set up one panel each (no GL).

    Args:
        runs: (name shown, or None for the folder's, run folder) per panel.
        size: (width, height) of each panel [px].
        camera: A named camera of the scene, or ``FIT``.
        shadows: Shadows and the floor reflection.
    """
    size, camera = tuple(size), str(camera)
    loaded = [load_run(folder, name) for name, folder in runs]
    built = [(run, *_prepare_model(run)) for run in loaded]
    fit = None
    if camera == FIT:
        # One view for every panel (the union of their extents): comparisons share a scale.
        boxes = np.array([_extent(run, m, d) for run, m, d in built])
        box = np.stack([boxes[:, 0].min(0), boxes[:, 1].max(0)])
        fit = _fit_camera(box, size, float(built[0][1].vis.global_.fovy))
    return [_make_panel(run, m, d, camera, size, bool(shadows), fit) for run, m, d in built]


def _make_panel(run: Run, model, data, camera: str, size, shadows: bool, fit) -> Panel:
    from tensegrity_sim.config.path import pose_from_rcm

    most = (int(model.vis.global_.offwidth), int(model.vis.global_.offheight))
    if size[0] > most[0] or size[1] > most[1]:
        raise RenderError(
            f"size {size[0]}x{size[1]}: the model allows at most {most[0]}x{most[1]} "
            "(<visual><global offwidth offheight>)"
        )

    rcm = run.scenario.path.rcm
    rcm3 = np.array([rcm[0], 0.0, rcm[1]])
    if fit is not None:
        forward = np.array([0.0, 1.0, 0.0])
        cam_pos = np.array(fit.lookat) - fit.distance * forward
        fovy = math.radians(float(model.vis.global_.fovy))
        view: Any = fit
    else:
        cam_id = _name2id(model, "CAMERA", camera)
        if cam_id < 0:
            raise RenderError(
                f"camera {camera!r}: the model's cameras are "
                f"{', '.join(_camera_names(model))}, or {FIT!r} (framed in code)"
            )
        cam_pos = data.cam_xpos[cam_id].copy()
        forward = -data.cam_xmat[cam_id].reshape(3, 3)[:, 2]
        fovy = math.radians(float(model.cam_fovy[cam_id]))
        view = cam_id
    # Metres per pixel in the RCM's plane: overlay widths are given in pixels.
    depth = float(np.dot(rcm3 - cam_pos, forward))
    m_per_px = 2.0 * max(depth, 1e-3) * math.tan(fovy / 2) / size[1]

    path = run.scenario.path
    rp = path.points(max(1e-3, 6.0 * m_per_px))  # ~6 px chords: smooth arcs, few geoms
    ref = pose_from_rcm(rp[:, 0], rp[:, 1], rcm, path.convention)
    s = run.series
    idx = decimate(s["x"], s["y"], 3.0 * m_per_px, _MAX_TRACE)  # ~3 px apart
    cables = tuple(model.tendon(t).id for t in cable_tendons(run.scenario.params))
    return Panel(
        run=run,
        model=model,
        data=data,
        view=view,
        size=size,
        shadows=shadows,
        ref_pts=towards(cam_pos, xz(ref[:, 0], ref[:, 1]), SHIFT_REF),
        trace_pts=towards(cam_pos, xz(s["x"][idx], s["y"][idx]), SHIFT_TRACE),
        trace_t=s["t"][idx],
        cam_pos=cam_pos,
        m_per_px=m_per_px,
        cables=cables,
        cable_rgba=model.tendon_rgba[list(cables)].copy(),
        cable_width=model.tendon_width[list(cables)].copy(),
    )
