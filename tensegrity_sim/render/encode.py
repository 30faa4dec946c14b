"""Video writers: MP4 (H.264, yuv420p, through imageio's ffmpeg) and looping GIF (Pillow).

Both write atomically: the MP4 to a temporary file renamed at the end, the GIF in memory and
then in one write; ``abort`` leaves no partial file.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from tensegrity_sim.render.overlays import AXIS_RGBA, REF_RGBA, SLACK_RGBA, TRACE_RGBA

__all__ = ["GifWriter", "Mp4Writer"]

_UMASK = os.umask(0)  # read the umask (it can only be read by setting it) ...
os.umask(_UMASK)  # ... and put it back: videos get the usual file permissions


class Mp4Writer:
    """H.264 / yuv420p through imageio's ffmpeg plugin, to a temporary file renamed at the end."""

    def __init__(self, path: Path, fps: float) -> None:
        import imageio.v2 as iio

        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600
        self.path, self.tmp = path, Path(tmp)
        self.writer = iio.get_writer(
            self.tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
            pixelformat="yuv420p",  # what QuickTime, browsers and slides play
            macro_block_size=2,  # sizes are even: never let imageio rescale the frames
            quality=8, ffmpeg_log_level="error",  # CRF 10: no visible loss
            # x264's veryfast preset: 15 instead of 40 ms of CPU per 1920x720 frame than its
            # default (medium), files as small, mean pixel difference 0.06 more (of 255)
            output_params=["-preset", "veryfast"],
        )  # fmt: skip

    def append(self, frame: np.ndarray) -> None:
        self.writer.append_data(frame)

    def finish(self) -> None:
        self.writer.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        try:
            self.writer.close()
        finally:
            self.tmp.unlink(missing_ok=True)


class GifWriter:
    """Looping GIF with one palette for all frames (no colour flicker)."""

    def __init__(self, path: Path, fps: float) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path, self.delay = path, round(1000.0 / fps)
        self.frames: list[Any] = []
        self.palette = None

    @staticmethod
    def _palette(first) -> Any:
        """Shading ramps of the model's and overlays' colours, the rest from the first frame.

        An adaptive palette of the first frame alone spends its entries on the background and
        floor and lacks the trace (not drawn yet) and the shades of a tilted platform.
        """
        from PIL import Image

        from tensegrity_sim.plant import mjcf

        keys = [mjcf.GREEN, mjcf.GREEN_DARK, mjcf.BLUE, mjcf.SPRING, mjcf.CABLE, mjcf.GREY,
                mjcf.NODE, (0.35, 0.75, 0.80), (0.30, 0.45, 0.95), (0.9, 0.1, 0.1), REF_RGBA,
                TRACE_RGBA, AXIS_RGBA, SLACK_RGBA]  # fmt: skip
        ramps = []
        for c in keys:
            c = np.asarray(c[:3], dtype=float)
            ramps += [np.clip(c * f, 0, 1) for f in (0.35, 0.5, 0.65, 0.8, 0.95, 1.1)]
            ramps += [c + (1 - c) * w for w in (0.3, 0.6)]
        fixed = [round(255 * v) for c in ramps for v in c]
        n_adaptive = 255 - len(ramps)
        adaptive = first.quantize(colors=n_adaptive, method=Image.Quantize.MEDIANCUT)
        colours = fixed + adaptive.getpalette()[: 3 * n_adaptive]
        pal = Image.new("P", (1, 1))
        pal.putpalette(colours + [255, 255, 255] * (256 - len(colours) // 3))
        return pal

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(frame)
        if self.palette is None:
            self.palette = self._palette(im)
        # Nearest palette colour, no dithering: flat areas stay flat and the file small.
        self.frames.append(im.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def finish(self) -> None:
        from tensegrity_sim.io.store import atomic_write_bytes

        buf = io.BytesIO()
        first, *rest = self.frames
        first.save(buf, format="GIF", save_all=True, append_images=rest, duration=self.delay,
                   loop=0, optimize=False)  # fmt: skip
        atomic_write_bytes(self.path, buf.getvalue())

    def abort(self) -> None:
        self.frames.clear()
