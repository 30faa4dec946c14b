"""The workspace figure (matplotlib): reachable set and self-motion range left, with the path.

Separate from ``tensegrity_sim.analyses.workspace`` (numpy only) so the analysis imports no
matplotlib.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tensegrity_sim.analyses.workspace import PathClearance, WorkspaceMap
from tensegrity_sim.config.path import RcmPath

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_workspace"]


def _save_figure(fig: Figure, out: str | Path) -> Path:
    """Render fig by the file's suffix (png/svg/pdf) and write it atomically."""
    from tensegrity_sim.io.store import atomic_write_bytes

    out = Path(out)
    fmt = out.suffix.lstrip(".").lower() or "png"
    meta = {"Software": None} if fmt == "png" else {"Date": None} if fmt == "svg" else {}
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=150, metadata=meta)
    atomic_write_bytes(out, buf.getvalue())
    return out


def plot_workspace(
    map: WorkspaceMap | Sequence[WorkspaceMap],
    path: RcmPath | None = None,
    out: str | Path | Sequence[str | Path] | None = None,
    *,
    clearance: PathClearance | None = None,
    title: str | None = None,
) -> Figure:
    """Figure of the reachable workspace and of the self-motion range left (one panel per map).

    Colour: the admissible arc length of the self-motion manifold in q-space [mm] (0: a
    single admissible configuration; grey: unreachable); black line: the boundary of the
    reachable set; the path (R0, phi) drawn with its waypoint names, and the point where it has
    the least self-motion left (``clearance``, computed for the first map's convention).

    Args:
        map: A map, or several (e.g. the scenario's convention and the other one).
        path: The path to draw (its convention should be the first map's).
        out: File(s) to write (.png, .svg, .pdf), atomically; None: only return the figure.
        clearance: ``path_clearance`` of the path (to mark its closest approach); optional.
        title: Figure title.

    Returns:
        The matplotlib Figure (Agg canvas; no pyplot state is touched).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    maps = [map] if isinstance(map, WorkspaceMap) else list(map)
    fig = Figure(figsize=(5.6 * len(maps) + 1.0, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(maps), squeeze=False)[0]
    vmax = max(float(np.nanmax(np.where(m.reachable, m.arc_length, 0.0))) for m in maps) * 1e3
    mesh = None
    for k, (ax, m) in enumerate(zip(axes, maps, strict=True)):
        mesh = _draw_map(ax, m, vmax)
        if path is not None:
            _draw_path(ax, path)
            if clearance is not None and k == 0:
                _mark_least_self_motion(ax, clearance)
            ax.legend(loc="lower center", fontsize=8, framealpha=0.85)
        ax.set_xlabel("tool angle φ [deg]")
        ax.set_ylabel("tool distance R0 from the RCM [mm]")
        ax.set_title(
            f"convention '{m.convention}'{' (scenario)' if k == 0 and len(maps) > 1 else ''}: "
            f"{100 * m.fraction_reachable:.1f} % reachable",
            fontsize=10,
        )
    if mesh is not None:
        fig.colorbar(
            mesh,
            ax=list(axes),
            label="self-motion range left: admissible arc length in q-space [mm]",
        )
    if title:
        fig.suptitle(title, fontsize=11)
    outs = [] if out is None else [out] if isinstance(out, str | Path) else list(out)
    for o in outs:
        _save_figure(fig, o)
    return fig


def _draw_map(ax, m: WorkspaceMap, vmax: float):
    """The map's arc length in colour (grey: unreachable) and the reachable set's boundary;
    returns the colour mesh (for the colour bar)."""
    ph, r0 = np.degrees(m.phi), m.R0 * 1e3
    c = np.ma.masked_where(~m.reachable, m.arc_length * 1e3)
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(
        ph,
        r0,
        c,
        shading="nearest",
        cmap="viridis",
        vmin=0.0,
        vmax=max(vmax, 1e-9),
        rasterized=True,
    )
    if m.reachable.any() and not m.reachable.all():
        ax.contour(ph, r0, m.reachable.astype(float), levels=[0.5], colors="k", linewidths=0.9)
    return mesh


def _draw_path(ax, path: RcmPath) -> None:
    """The path in (phi, R0) with each distinct waypoint marked and named."""
    pts = path.points(1e-3)
    ax.plot(np.degrees(pts[:, 1]), pts[:, 0] * 1e3, color="tab:red", lw=1.6, label="path")
    seen: set[tuple[float, float]] = set()
    for w in path.waypoints:
        key = (round(w.R0, 9), round(w.phi, 9))
        if key in seen:
            continue
        seen.add(key)
        ax.plot(np.degrees(w.phi), w.R0 * 1e3, "o", color="tab:red", ms=4)
        ax.annotate(
            w.name,
            (np.degrees(w.phi), w.R0 * 1e3),
            textcoords="offset points",
            xytext=(4, 4),
            color="tab:red",
            fontsize=10,
            fontweight="bold",
        )


def _mark_least_self_motion(ax, clearance: PathClearance) -> None:
    """A cross where the path has the least self-motion left."""
    i = int(np.argmin(np.where(clearance.stats.reachable, clearance.stats.arc_length, -1.0)))
    ax.plot(
        np.degrees(clearance.phi[i]),
        clearance.R0[i] * 1e3,
        "X",
        ms=9,
        color="white",
        mec="k",
        label=f"least self-motion on the path ({clearance.stats.arc_length[i] * 1e3:.1f} mm)",
    )
