"""What is drawn into the renderer's scene over the mechanism: a ``Panel`` and its frame.

Added after ``update_scene`` as decor geoms: the reference path (the scenario's ``RcmPath``
mapped to poses; the paper's (x, y) plane is MuJoCo's x-z plane), the end-effector trace so far
(logged x, y), the reference point x*(t); the tool axis from O_m along ``tool_axis(phi,
convention)`` up to R0* + 4 cm, through the RCM; the RCM crosshair. Slack cables (logged pull
<= ``SLACK_TENSION``) are drawn thin and grey instead of dark blue.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tensegrity_sim.render.replay import set_replay_state

if TYPE_CHECKING:
    from tensegrity_sim.render.replay import Run

__all__ = [
    "AXIS_BEYOND",
    "AXIS_RGBA",
    "RCM_RGBA",
    "REF_RGBA",
    "SHIFT_REF",
    "SHIFT_TRACE",
    "SLACK_RGBA",
    "SLACK_TENSION",
    "TRACE_RGBA",
    "Panel",
    "decimate",
    "draw_panel",
    "style_cables",
    "towards",
    "xz",
]

SLACK_TENSION = 1e-6
"""A cable whose logged pull is at or below this is drawn slack [N]."""

# Overlay colours (RGBA) and widths at 720 px image height [px]; scaled with the height.
REF_RGBA = (0.05, 0.06, 0.09, 1.0)
TRACE_RGBA = (0.90, 0.10, 0.70, 1.0)
AXIS_RGBA = (0.85, 0.08, 0.08, 1.0)
RCM_RGBA = (0.0, 0.0, 0.0, 1.0)
SLACK_RGBA = (0.62, 0.62, 0.62, 0.7)
_REF_PX, _TRACE_PX, _AXIS_PX, _RCM_PX, _MARK_PX, _CROSS_PX = 5.0, 2.5, 2.5, 2.5, 5.0, 12.0
# Overlays are moved this far towards the camera along each point's line of sight [m]: they
# are drawn in front of the bodies (at most 15 mm in front of the plane) and still project onto
# the same pixels; each layer a few mm nearer than the one it covers (no z-fighting).
SHIFT_REF, SHIFT_TRACE, _SHIFT_AXIS, _SHIFT_MARK = 0.030, 0.034, 0.032, 0.038
AXIS_BEYOND = 0.04  # the tool axis is drawn to R0* + this, past the RCM [m]


@dataclass
class Panel:
    """One run as drawn: its model, camera, overlays and caption (no GL until ``open``).

    Attributes:
        run: The run folder's content.
        model: Its replay model (tool stub hidden; cable styles changed per frame).
        data: The replay data.
        view: The camera drawn from: a model camera id, or a free ``MjvCamera`` (``fit``).
        size: (width, height) [px].
        shadows: Shadows and reflections on.
        ref_pts: Reference path, world coordinates moved towards the camera [m], (n, 3).
        trace_pts: Decimated logged O_m positions, likewise [m], (n, 3).
        trace_t: Their times [s], (n,).
        cam_pos: Camera position [m], (3,).
        m_per_px: Metres per pixel in the plane of the RCM [m].
        cables: Tendon ids of cables c1, c2.
        cable_rgba: The model's cable colours, (2, 4).
        cable_width: The model's cable widths [m], (2,).
        renderer: The mujoco.Renderer once opened.
    """

    run: Run
    model: Any
    data: Any
    view: Any
    size: tuple[int, int]
    shadows: bool
    ref_pts: np.ndarray
    trace_pts: np.ndarray
    trace_t: np.ndarray
    cam_pos: np.ndarray
    m_per_px: float
    cables: tuple[int, int]
    cable_rgba: np.ndarray
    cable_width: np.ndarray
    renderer: Any = None

    def open(self) -> None:
        """Create the renderer (needs a working GL backend)."""
        import mujoco

        w, h = self.size
        self.renderer = mujoco.Renderer(self.model, h, w)
        flags = self.renderer.scene.flags
        # Shadows cost ~4x the frame time with Mesa on the CPU and clutter the floor; the
        # mirror-like floor reflection doubles the mechanism: both off unless asked for.
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.shadows

    def close(self) -> None:
        """Free the renderer's GL context."""
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


def xz(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The paper's plane (x, y) -> MuJoCo's (x, 0, z), shape (n, 3)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return np.stack([x, np.zeros_like(x), y], axis=-1)


def towards(cam_pos: np.ndarray, pts: np.ndarray, shift: float) -> np.ndarray:
    """Points moved ``shift`` [m] towards the camera along their lines of sight [m]."""
    v = cam_pos - pts
    dist = np.linalg.norm(v, axis=-1, keepdims=True)
    return pts + v * (shift / np.maximum(dist, 1e-9))


def decimate(x: np.ndarray, y: np.ndarray, spacing: float, most: int) -> np.ndarray:
    """Indices of points at least ``spacing`` apart along the curve (first and last kept)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    spacing = max(spacing, s[-1] / most)
    if s[-1] <= 0:
        return np.array([0, len(x) - 1])
    keep = np.searchsorted(s, np.arange(0.0, s[-1], spacing))
    return np.unique(np.concatenate([keep, [len(x) - 1]]))


def _add_geom(scene, kind: int, rgba, pos, size, mat=None) -> bool:
    """Append a decor geom to the renderer's scene; False (nothing added) when it is full."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return False
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g,
        kind,
        np.asarray(size, dtype=float),
        np.asarray(pos, dtype=float),
        np.eye(3).ravel() if mat is None else np.asarray(mat, dtype=float),
        np.asarray(rgba, dtype=np.float32),
    )
    g.category = mujoco.mjtCatBit.mjCAT_DECOR  # not a model object
    g.emission, g.specular = 0.35, 0.0  # flat-looking colour whatever the lights
    scene.ngeom += 1
    return True


def _ribbon(scene, a: np.ndarray, b: np.ndarray, width: float, rgba, cam: np.ndarray) -> bool:
    """A flat box from a to b [m], ``width`` wide [m], its broad face towards the camera.

    Why not mjGEOM_LINE: with Mesa (llvmpipe) wide GL lines get wrong depths (the skybox and
    sites showed through them, bars hid them); and capsules cost ~900 triangles each.
    """
    import mujoco

    d = b - a
    length = float(np.linalg.norm(d))
    if length <= 0.0:
        return True
    e1 = d / length
    v = cam - 0.5 * (a + b)
    e2 = v - np.dot(v, e1) * e1
    n2 = float(np.linalg.norm(e2))
    if n2 <= 0.0:
        return True  # seen end-on: nothing to draw
    e2 /= n2
    mat = np.column_stack([e1, e2, np.cross(e1, e2)]).ravel()
    # Half a width of overlap at each end closes the joints of a polyline.
    size = [0.5 * (length + width), 1e-4, 0.5 * width]
    return _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, rgba, 0.5 * (a + b), size, mat)


def _polyline(scene, pts: np.ndarray, width: float, rgba, cam: np.ndarray) -> None:
    for a, b in itertools.pairwise(pts):
        if not _ribbon(scene, a, b, width, rgba, cam):
            return


def style_cables(p: Panel, j: int) -> None:
    """Cables whose logged pull at timeseries row j is <= SLACK_TENSION: grey and thinner."""
    m, s = p.model, p.run.series
    for k, (tid, col) in enumerate(zip(p.cables, ("tension_c1", "tension_c2"), strict=True)):
        slack = s[col][j] <= SLACK_TENSION
        m.tendon_rgba[tid] = SLACK_RGBA if slack else p.cable_rgba[k]
        m.tendon_width[tid] = 0.5 * p.cable_width[k] if slack else p.cable_width[k]


def draw_panel(p: Panel, i: int, j: int) -> np.ndarray:
    """Render states row i (timeseries row j) of the panel's run -> (h, w, 3) uint8."""
    import mujoco

    from tensegrity_sim.path import tool_axis

    run, s = p.run, p.run.series
    set_replay_state(p.model, p.data, run.states[i])
    style_cables(p, j)

    r = p.renderer
    r.update_scene(p.data, camera=p.view)
    scene, cam = r.scene, p.cam_pos
    px = max(p.size[1] / 720.0, 0.5) * p.m_per_px  # widths are given in pixels at 720 p
    _polyline(scene, p.ref_pts, _REF_PX * px, REF_RGBA, cam)
    done = p.trace_pts[p.trace_t <= s["t"][j]]
    now = towards(cam, xz([s["x"][j]], [s["y"][j]]), SHIFT_TRACE)
    _polyline(scene, np.concatenate([done, now]), _TRACE_PX * px, TRACE_RGBA, cam)
    # Reference point x*(t): a small dark sphere on the path.
    if "x_ref" in s and "y_ref" in s:
        ref_now = towards(cam, xz([s["x_ref"][j]], [s["y_ref"][j]]), _SHIFT_MARK)[0]
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        _add_geom(scene, sphere, REF_RGBA, ref_now, [_MARK_PX * px] * 3)
    # Tool axis from O_m towards (and a little past) the RCM.
    om = np.array([s["x"][j], s["y"][j]])
    axis = tool_axis(s["phi"][j], run.scenario.path.convention)
    tip = om + (s["R0_ref"][j] + AXIS_BEYOND) * axis
    a, b = towards(cam, xz([om[0], tip[0]], [om[1], tip[1]]), _SHIFT_AXIS)
    _ribbon(scene, a, b, _AXIS_PX * px, AXIS_RGBA, cam)
    # RCM crosshair (the scene's red site marks the point itself).
    rcm = run.scenario.path.rcm
    c = towards(cam, xz([rcm[0]], [rcm[1]]), _SHIFT_MARK)[0]
    for d in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])):
        arm = _CROSS_PX * px * d
        _ribbon(scene, c - arm, c + arm, _RCM_PX * px, RCM_RGBA, cam)
    return r.render()
