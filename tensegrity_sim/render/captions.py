"""Caption and legend drawn on each panel's image with Pillow.

The caption (top left): the run's name and status, the time [s], the control law and k in the
scenario's units, the radius error [mm] and angle error [deg] at that tick. The legend (bottom
left) names the overlays in their colours.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tensegrity_sim.render.overlays import AXIS_RGBA, RCM_RGBA, REF_RGBA, SLACK_RGBA, TRACE_RGBA
from tensegrity_sim.runs.health import SLACK_N

if TYPE_CHECKING:
    from tensegrity_sim.render.overlays import Panel
    from tensegrity_sim.render.replay import Run

__all__ = ["annotate"]

_FONTS: dict[int, Any] = {}


def _font(size: int):
    """DejaVu Sans from matplotlib (has ², °, φ), else Pillow's default font."""
    if size not in _FONTS:
        from PIL import ImageFont

        try:
            import matplotlib

            path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
            _FONTS[size] = ImageFont.truetype(str(path), size)
        except (ImportError, OSError):
            _FONTS[size] = ImageFont.load_default(size)
    return _FONTS[size]


def annotate(img: np.ndarray, p: Panel, j: int, t: float, legend: bool) -> np.ndarray:
    """Caption (top left) and legend (bottom left) drawn on the panel image.

    Args:
        img: The rendered panel, (h, w, 3) uint8.
        p: The panel.
        j: The timeseries row shown.
        t: Video time, as simulated time [s].
        legend: Draw the legend.
    """
    from PIL import Image, ImageDraw

    run, s = p.run, p.run.series
    h = img.shape[0]
    fs = max(8, round(h / 34))
    font = _font(fs)
    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im, "RGBA")
    ended = t > run.states[-1, 0] + 0.5 * _tick(run)
    status = "" if run.status == "ok" else f"  [{run.status}]"
    lines = [
        f"{run.name}{status}",
        f"t = {t:.2f} s" + (f"  (run ended at {run.states[-1, 0]:.2f} s)" if ended else ""),
        run.scenario.controller.caption(),
        f"radius error {s['radius_error'][j] * 1e3:.3f} mm,  "
        f"angle error {math.degrees(s['angle_error'][j]):.3f}°",
    ]
    pad, gap = max(4, fs // 3), max(2, fs // 5)
    _text_box(draw, (pad, pad), lines, font, fs, pad, gap)
    if legend:
        _legend(draw, h, max(9, round(0.8 * fs)))
    return np.asarray(im)


def _legend(draw, h: int, fs: int) -> None:
    """The overlays' legend in the bottom left corner, in font size fs [px]."""
    items = [
        ("line", REF_RGBA, "reference path, x*(t) ●"),
        ("line", TRACE_RGBA, "end-effector trace (logged x, y)"),
        ("line", AXIS_RGBA, "tool axis (through the RCM)"),
        ("cross", RCM_RGBA, "RCM"),
        ("line", SLACK_RGBA, f"slack cable (pull < {SLACK_N:g} N)"),
    ]
    font = _font(fs)
    pad, gap = max(4, fs // 3), max(2, fs // 5)
    swatch, lh, lw = 2 * fs, fs + gap, max(2, round(fs / 6))
    y0 = h - pad - len(items) * lh - 2 * pad
    width = swatch + pad + max(draw.textlength(text, font=font) for *_, text in items)
    draw.rectangle([pad, y0, pad + width + 2 * pad, h - pad], fill=(255, 255, 255, 190))
    x0 = 2 * pad
    for k, (kind, rgba, text) in enumerate(items):
        y = y0 + pad + k * lh + lh // 2
        col = tuple(round(255 * c) for c in rgba[:3])
        if kind == "cross":
            cx, r = x0 + swatch // 2, max(2, fs // 6)
            draw.line([cx - fs // 2, y, cx + fs // 2, y], fill=col, width=lw)
            draw.line([cx, y - fs // 2, cx, y + fs // 2], fill=col, width=lw)
            draw.ellipse([cx - r, y - r, cx + r, y + r], fill=(217, 26, 26))
        else:
            draw.line([x0, y, x0 + swatch, y], fill=col, width=lw)
        draw.text((x0 + swatch + pad, y), text, fill=(20, 20, 20), font=font, anchor="lm")


def _text_box(draw, xy, lines, font, fs: int, pad: int, gap: int) -> None:
    x, y = xy
    width = max(draw.textlength(line, font=font) for line in lines)
    height = len(lines) * (fs + gap) - gap
    draw.rectangle([x, y, x + width + 2 * pad, y + height + 2 * pad], fill=(255, 255, 255, 200))
    for k, line in enumerate(lines):
        font_k = font if k else _font(round(fs * 1.1))
        draw.text((x + pad, y + pad + k * (fs + gap)), line, fill=(10, 10, 10), font=font_k)


def _tick(run: Run) -> float:
    t = run.states[:, 0]
    return float(np.median(np.diff(t))) if len(t) > 1 else 0.0
