"""What is drawn into the renderer's scene over the mechanism: a ``Panel`` and its frame.

Added after ``update_scene`` as decor geoms: the reference path (the scenario's ``RcmPath``
mapped to poses; the paper's (x, y) plane is MuJoCo's x-z plane), the end-effector trace so far
(logged x, y), the reference point x*(t); the tool axis from O_m along ``tool_axis(phi,
convention)`` up to R0* + 4 cm, through the RCM; the RCM crosshair. Slack cables (logged pull
below ``runs.health.SLACK_N``, ``is_slack``) are drawn thin and grey instead of dark blue.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from tensegrity_sim.plant.layout import layout_of
from tensegrity_sim.render.replay import set_replay_state
from tensegrity_sim.runs.health import is_slack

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
    "TRACE_RGBA",
    "Marks",
    "Panel",
    "Ribbons",
    "add_geom",
    "add_ribbons",
    "decimate",
    "draw_overlays",
    "draw_panel",
    "panel_ribbons",
    "ribbons",
    "style_cables",
    "towards",
    "width_scale",
    "xz",
]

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
        ribbons: The reference path's and the trace's ribbons (``panel_ribbons``), once drawn.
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
    ribbons: tuple[Ribbons, Ribbons] | None = None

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


def add_geom(scene, kind: int, rgba, pos, size, mat=None) -> bool:
    """Append a decor geom to a scene (``MjvScene``); False (nothing added) when it is full."""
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


class Ribbons(NamedTuple):
    """The flat boxes of a polyline (``ribbons``), one per drawn segment.

    Attributes:
        pos: Box centres [m], shape (n, 3).
        mat: Orientations, row-major 3x3 (columns: along, towards the camera, across), (n, 9).
        size: Half sizes [m], shape (n, 3).
        segment: Index of each box's segment in the polyline (zero-length segments and
            segments seen end-on are left out), shape (n,).
    """

    pos: np.ndarray
    mat: np.ndarray
    size: np.ndarray
    segment: np.ndarray


def ribbons(pts: np.ndarray, width: float, cam: np.ndarray) -> Ribbons:
    """Flat boxes along the polyline pts [m], (n, 3), ``width`` wide [m], facing cam [m].

    Each box runs from one point to the next with its broad face towards the camera. Why not
    mjGEOM_LINE: with Mesa (llvmpipe) wide GL lines get wrong depths (the skybox and sites
    showed through them, bars hid them); and capsules cost ~900 triangles each.
    """
    pts = np.asarray(pts, dtype=float).reshape(-1, 3)
    a, b = pts[:-1], pts[1:]
    d = b - a
    length = np.linalg.norm(d, axis=-1)
    e1 = d / np.maximum(length, 1e-300)[:, None]
    v = np.asarray(cam, dtype=float) - 0.5 * (a + b)
    e2 = v - np.sum(v * e1, axis=-1, keepdims=True) * e1
    n2 = np.linalg.norm(e2, axis=-1)
    keep = np.flatnonzero((length > 0.0) & (n2 > 0.0))  # else nothing to draw
    e1, e2 = e1[keep], e2[keep] / n2[keep, None]
    mat = np.stack([e1, e2, np.cross(e1, e2)], axis=-1).reshape(-1, 9)
    # Half a width of overlap at each end closes the joints of a polyline.
    size = np.column_stack([0.5 * (length[keep] + width), np.full(len(keep), 1e-4),
                            np.full(len(keep), 0.5 * width)])  # fmt: skip
    return Ribbons(0.5 * (a + b)[keep], mat, size, keep)


def add_ribbons(scene, rib: Ribbons, rgba, count: int | None = None) -> bool:
    """Append the first ``count`` (all if None) boxes of rib; False when the scene filled up."""
    import mujoco

    box = mujoco.mjtGeom.mjGEOM_BOX
    for k in range(len(rib.pos) if count is None else count):
        if not add_geom(scene, box, rgba, rib.pos[k], rib.size[k], rib.mat[k]):
            return False
    return True


def width_scale(p: Panel) -> float:
    """Metres per overlay pixel: widths are given in pixels at 720 px image height [m]."""
    return max(p.size[1] / 720.0, 0.5) * p.m_per_px


def panel_ribbons(p: Panel) -> tuple[Ribbons, Ribbons]:
    """The reference path's and the whole trace's ribbons, facing the panel's camera."""
    px = width_scale(p)
    return (ribbons(p.ref_pts, _REF_PX * px, p.cam_pos),
            ribbons(p.trace_pts, _TRACE_PX * px, p.cam_pos))  # fmt: skip


def style_cables(p: Panel, j: int) -> None:
    """Cables slack (``is_slack``) at timeseries row j: grey and thinner."""
    m, s = p.model, p.run.series
    columns = layout_of(p.run.scenario.params).groups["cable_tension"]
    for k, (tid, col) in enumerate(zip(p.cables, columns, strict=True)):
        slack = is_slack(s[col][j])
        m.tendon_rgba[tid] = SLACK_RGBA if slack else p.cable_rgba[k]
        m.tendon_width[tid] = 0.5 * p.cable_width[k] if slack else p.cable_width[k]


class Marks(NamedTuple):
    """What one instant draws over the paths (``draw_overlays``).

    Attributes:
        om: O_m, the end-effector point (x, y) [m]: the trace's end and the tool axis' start.
        phi: The platform angle [rad] (the tool axis' direction).
        R0_ref: The reference tool distance [m] (the axis is drawn to R0* + ``AXIS_BEYOND``).
        ref: The reference point x*(t) (x, y) [m], or None.
        rcm: O_RCM (x, y) [m].
        convention: The RCM convention (``paper`` or ``normal``).
    """

    om: tuple[float, float]
    phi: float
    R0_ref: float
    ref: tuple[float, float] | None
    rcm: tuple[float, float]
    convention: str


def draw_panel(p: Panel, i: int, j: int) -> np.ndarray:
    """Render states row i (timeseries row j) of the panel's run -> (h, w, 3) uint8."""
    set_replay_state(p.model, p.data, p.run.states[i])
    style_cables(p, j)
    r = p.renderer
    r.update_scene(p.data, camera=p.view)
    if p.ribbons is None:
        p.ribbons = panel_ribbons(p)
    ref, trace = p.ribbons
    s = p.run.series
    m = int(np.searchsorted(p.trace_t, s["t"][j], side="right"))  # trace points done
    full = int(np.searchsorted(trace.segment, m - 1))  # the segments between them
    ref_now = (s["x_ref"][j], s["y_ref"][j]) if "x_ref" in s and "y_ref" in s else None
    path = p.run.scenario.path
    marks = Marks((s["x"][j], s["y"][j]), s["phi"][j], s["R0_ref"][j], ref_now,
                  tuple(path.rcm), path.convention)  # fmt: skip
    draw_overlays(r.scene, ref, trace, full, p.trace_pts[max(m - 1, 0)], marks,
                  width_scale(p), p.cam_pos)  # fmt: skip
    return r.render()


def draw_overlays(
    scene, ref: Ribbons, trace: Ribbons, full: int, last: np.ndarray, marks: Marks, px: float,
    cam: np.ndarray,
) -> None:  # fmt: skip
    """Add the overlays of one instant to a scene (a renderer's, or a live viewer's).

    Args:
        scene: The ``MjvScene`` to add decor geoms to.
        ref: The reference path's ribbons, facing cam.
        trace: The trace's ribbons, facing cam; the first ``full`` are drawn, then one from
            ``last`` (the last trace point drawn, moved towards the camera [m], (3,)) to O_m.
        full: How many of the trace's ribbons are drawn.
        last: See ``trace``.
        marks: O_m, the tool axis, x*(t), the RCM.
        px: Metres per overlay pixel (``width_scale``) [m].
        cam: The camera's position [m], (3,).
    """
    import mujoco

    from tensegrity_sim.config.path import tool_axis

    add_ribbons(scene, ref, REF_RGBA)
    om = np.asarray(marks.om, dtype=float)
    now = towards(cam, xz([om[0]], [om[1]]), SHIFT_TRACE)
    if add_ribbons(scene, trace, TRACE_RGBA, full):
        seg = np.concatenate([np.reshape(last, (1, 3)), now])
        add_ribbons(scene, ribbons(seg, _TRACE_PX * px, cam), TRACE_RGBA)
    # Reference point x*(t): a small dark sphere on the path.
    if marks.ref is not None:
        ref_now = towards(cam, xz([marks.ref[0]], [marks.ref[1]]), _SHIFT_MARK)[0]
        add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, REF_RGBA, ref_now, [_MARK_PX * px] * 3)
    # Tool axis from O_m towards (and a little past) the RCM.
    tip = om + (marks.R0_ref + AXIS_BEYOND) * tool_axis(marks.phi, marks.convention)
    ends = towards(cam, xz([om[0], tip[0]], [om[1], tip[1]]), _SHIFT_AXIS)
    add_ribbons(scene, ribbons(ends, _AXIS_PX * px, cam), AXIS_RGBA)
    # RCM crosshair (the scene's red site marks the point itself).
    c = towards(cam, xz([marks.rcm[0]], [marks.rcm[1]]), _SHIFT_MARK)[0]
    for d in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])):
        arm = _CROSS_PX * px * d
        add_ribbons(scene, ribbons(np.stack([c - arm, c + arm]), _RCM_PX * px, cam), RCM_RGBA)
