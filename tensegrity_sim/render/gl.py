"""OpenGL backends: probing them, and rendering in a subprocess with one that works.

Without a display ``MUJOCO_GL`` defaults to ``egl`` (headless; Mesa renders on the CPU without a
GPU; set by ``import tensegrity_sim``), with one MuJoCo's default (GLFW). The backend is fixed
when ``mujoco`` is first imported, so when the renderer cannot be created in this process, the
other backends are probed in a subprocess and the job runs in a subprocess with the first that
works (``python -m tensegrity_sim.render --worker JOB``); when none works, ``RenderError`` says
what to install. Several rendering processes (``render.parallel``) are started with the backend
found to work.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

from controllers.errors import TensegrityError
from tensegrity_sim.render.job import RenderJob, check_job, execute, frame_plan, worker_command
from tensegrity_sim.render.parallel import render_parallel, worker_count
from tensegrity_sim.render.replay import RenderError

__all__ = ["dispatch", "run_in_subprocess", "worker"]

_INSTALL = (
    "install an OpenGL backend for offscreen rendering: EGL (preferred; GPU or Mesa on the "
    "CPU), on Debian/Ubuntu `sudo apt-get install libegl1 libgl1-mesa-dri`, or OSMesa "
    "(software), `sudo apt-get install libosmesa6`; MUJOCO_GL=egl|osmesa selects the backend"
)


def _probe() -> None:
    """Create a renderer and draw one tiny frame (raises when the GL backend does not work)."""
    import mujoco

    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
    r = mujoco.Renderer(m, 16, 16)
    try:
        r.update_scene(mujoco.MjData(m))
        r.render()
    finally:
        r.close()


# The same, standalone: a subprocess probe must not depend on this package importing.
_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
r = mujoco.Renderer(m, 16, 16)
r.update_scene(mujoco.MjData(m))
r.render()
r.close()
"""
_in_process: tuple[bool, str] | None = None


def _backend() -> str:
    """The backend of this process (fixed when mujoco was imported)."""
    mod = sys.modules.get("mujoco.rendering.classic.gl_context")
    name = getattr(mod, "_MUJOCO_GL", None) if mod is not None else None
    return str(name if name is not None else os.environ.get("MUJOCO_GL", "")) or "glfw"


def _gl_in_process() -> tuple[bool, str]:
    """Whether a renderer can be created in this process (cached), and why not."""
    global _in_process
    if _in_process is None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # glfw warns before it fails without a display
                _probe()
            _in_process = (True, "")
        except Exception as e:
            _in_process = (False, f"{type(e).__name__}: {e}".strip().splitlines()[0])
    return _in_process


def _child_env(backend: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    root = str(Path(__file__).resolve().parents[2])  # this package, installed or not
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    return env


def _probe_backend(backend: str) -> tuple[bool, str]:
    """Whether MUJOCO_GL=backend can render, tried in a fresh subprocess; and why not."""
    try:
        r = subprocess.run(
            [sys.executable, "-c", _PROBE], env=_child_env(backend), capture_output=True,
            text=True, timeout=120,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as e:
        return False, str(e)
    if r.returncode == 0:
        return True, ""
    tail = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    return False, tail[-1] if tail else f"exit code {r.returncode}"


def _fallbacks(current: str) -> list[str]:
    return [b for b in ("egl", "osmesa") if b != current]


def run_in_subprocess(job: RenderJob, backend: str) -> Path:
    """Render the job in ``python -m tensegrity_sim.render --worker`` with MUJOCO_GL=backend."""
    fd, err = tempfile.mkstemp(prefix="tensegrity-render-", suffix=".txt")
    os.close(fd)
    try:
        job = dataclasses.replace(job, error_file=Path(err))
        r = subprocess.run(worker_command(job), env=_child_env(backend))
        msg = Path(err).read_text(encoding="utf-8").strip()
    finally:
        Path(err).unlink(missing_ok=True)
    if r.returncode == 130:
        raise KeyboardInterrupt
    if r.returncode != 0:
        raise RenderError(msg or f"rendering with MUJOCO_GL={backend} failed ({r.returncode})")
    return job.out


def dispatch(job: RenderJob) -> Path:
    """Render the job: here, in worker processes, or in a subprocess with a backend that works.

    One process (``job.workers == 1``, or a short video) renders here when GL works in this
    process, else in a subprocess with the first fallback backend that works; more processes
    (``render.parallel``) use this process's backend if it works, else that fallback.
    """
    ok, why = _gl_in_process()
    workers = job.workers
    if ok and workers == 1:
        return execute(job)  # validates every input before it opens a GL context
    try:
        panels = check_job(job)  # bad input fails here, with its own message, not as GL's
    except TensegrityError:
        raise
    except Exception:  # mujoco itself does not import here (bad MUJOCO_GL): the worker checks
        panels = None
    backend = _backend() if ok else _working_fallback(why)
    if panels is not None:
        plan = frame_plan(job, panels)
        n = worker_count(len(plan.times), workers)
        if n > 1:
            return render_parallel(job, panels, plan, n, _child_env(backend))
        if ok:
            return execute(job, panels)
    return run_in_subprocess(job, backend)


def _working_fallback(why: str) -> str:
    """The first other backend that renders in a subprocess; RenderError when none does."""
    current = _backend()
    reasons = [f"MUJOCO_GL={current}: {why}"]
    for backend in _fallbacks(current):
        ok, why_b = _probe_backend(backend)
        if ok:
            return backend
        reasons.append(f"MUJOCO_GL={backend}: {why_b}")
    raise RenderError("no OpenGL backend works (" + "; ".join(reasons) + "): " + _INSTALL)


def worker(argv: list[str]) -> int:
    """``python -m tensegrity_sim.render --worker JOB``: render a job, errors to a file."""
    job = RenderJob.from_data(json.loads(argv[argv.index("--worker") + 1]))
    try:
        execute(job)
        return 0
    except KeyboardInterrupt:
        return 130
    except Exception as e:  # reported to the parent, which raises RenderError with it
        msg = str(e) if isinstance(e, TensegrityError) else f"{type(e).__name__}: {e}"
        Path(job.error_file).write_text(msg, encoding="utf-8")  # type: ignore[arg-type]
        return 2
