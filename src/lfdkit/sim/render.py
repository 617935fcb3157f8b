"""Offscreen rendering of recorded demonstrations (MuJoCo's ``Renderer``).

The OpenGL back-end must be chosen before MuJoCo is imported. Importing :mod:`lfdkit.sim` sets
``MUJOCO_GL=egl`` unless it is set already; :func:`choose_backend` (used by ``lfdkit render``,
which runs it before importing the simulator) probes EGL, then OSMesa, in a subprocess and, when
none works, raises :class:`RenderError` naming the system package that is missing. A
demonstration is replayed kinematically from its channels (arm joints, gripper opening, object
poses) in the scene its seed builds, so no physics runs while rendering.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.errors import LfdkitError

__all__ = ["RenderError", "choose_backend", "frame", "render_demo", "write_frames"]

PACKAGES = {
    "egl": "libegl1 (with libegl-mesa0 or a GPU driver providing EGL)",
    "osmesa": "libosmesa6",
    "glfw": "libglfw3 and a display",
}


class RenderError(LfdkitError, RuntimeError):
    """Rendering is not possible here (no OpenGL back-end, missing writer plugin)."""


def probe(backend: str) -> tuple[bool, str]:
    """Whether MuJoCo can open an offscreen context with ``MUJOCO_GL=backend`` (tried in a
    subprocess, since the back-end is fixed when MuJoCo is imported); ``(ok, last error)``."""
    env = {**os.environ, "MUJOCO_GL": backend}
    if backend == "osmesa":
        env["PYOPENGL_PLATFORM"] = "osmesa"
    code = "import mujoco; c = mujoco.GLContext(8, 8); c.make_current(); c.free()"
    try:
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=60)
    except subprocess.TimeoutExpired:
        return False, "timed out"
    return res.returncode == 0, (res.stderr.strip().splitlines() or [""])[-1]


def choose_backend() -> str:
    """Pick the OpenGL back-end before MuJoCo is imported: ``MUJOCO_GL`` if set, else the first
    of EGL and OSMesa that works (sets ``MUJOCO_GL``). Once MuJoCo is imported its back-end is
    fixed and is returned as is.

    Raises :class:`RenderError` naming the missing system packages when none works.
    """
    current = os.environ.get("MUJOCO_GL")
    if "mujoco" in sys.modules:
        return current or "glfw"
    candidates = [current] if current else ["egl", "osmesa"]
    errors = []
    for backend in candidates:
        ok, why = probe(backend)
        if ok:
            os.environ["MUJOCO_GL"] = backend
            if backend == "osmesa":
                os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            return backend
        errors.append(f"MUJOCO_GL={backend}: {why}; install {PACKAGES.get(backend, backend)}")
    raise RenderError("no OpenGL back-end works for offscreen rendering:\n  "
                      + "\n  ".join(errors))


def frame(renderer: Any, data: Any, camera: str = "front") -> np.ndarray:
    """One ``(H, W, 3)`` uint8 image of ``data`` seen from ``camera``."""
    renderer.update_scene(data, camera=camera)
    return renderer.render().copy()


def render_demo(demo: Any, width: int = 640, height: int = 480, camera: str = "front",
                every: int = 4, indices: Any = None) -> list[np.ndarray]:
    """Images of every ``every``-th sample of ``demo`` (a simulated demonstration), or of the
    samples ``indices`` when given.

    The scene is rebuilt from ``demo.meta["task"]`` and ``demo.meta["seed"]``.
    """
    import mujoco

    from lfdkit.sim.tasks import make_task

    task_name, seed = demo.meta.get("task"), demo.meta.get("seed")
    if task_name is None or seed is None:
        raise RenderError(f"demo {demo.name!r} has no task/seed in its meta; only simulated "
                          "demonstrations can be rendered")
    layout = demo.meta.get("layout") or {}
    family = layout.get("family") if isinstance(layout, dict) else None
    task = make_task(str(task_name), **({"family": family} if family else {}))
    task.reset(int(seed))
    m, d = task.model, task.data
    try:
        renderer = mujoco.Renderer(m, height, width)
    except Exception as err:  # noqa: BLE001 - report any GL failure as a user-facing error
        backend = os.environ.get("MUJOCO_GL", "glfw")
        raise RenderError(f"could not open an offscreen renderer with MUJOCO_GL={backend}: "
                          f"{err}; install {PACKAGES.get(backend, backend)} or set MUJOCO_GL "
                          "to a back-end that works (egl, osmesa)") from None
    images = []
    try:
        idx = range(0, len(demo), max(1, int(every))) if indices is None else indices
        for i in idx:
            task.set_state(demo, i)
            images.append(frame(renderer, d, camera))
    finally:
        renderer.close()
    return images


def write_frames(images: list[np.ndarray], out: str | os.PathLike, fps: float = 25.0,
                 columns: int = 4, sheet: int = 8) -> Path:
    """Write ``images`` as a video (``.mp4``, ``.gif``) or a contact sheet (``.png``)."""
    import imageio.v3 as iio

    out = Path(out)
    suffix = out.suffix.lower()
    if not images:
        raise RenderError("nothing to render: the demonstration is empty")
    if suffix == ".png":
        idx = np.linspace(0, len(images) - 1, min(sheet, len(images))).round().astype(int)
        tiles = [images[i] for i in sorted(set(idx.tolist()))]
        h, w, _ = tiles[0].shape
        rows = -(-len(tiles) // columns)
        canvas = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
        for k, img in enumerate(tiles):
            r, c = divmod(k, columns)
            canvas[r * h:(r + 1) * h, c * w:(c + 1) * w] = img
        iio.imwrite(out, canvas)
    elif suffix == ".mp4":
        if importlib.util.find_spec("imageio_ffmpeg") is None:
            raise RenderError("writing .mp4 needs the Python package imageio-ffmpeg "
                              "(pip install imageio-ffmpeg); .gif and .png work without it")
        iio.imwrite(out, np.stack(images), fps=fps, codec="libx264", plugin="FFMPEG")
    elif suffix == ".gif":
        iio.imwrite(out, np.stack(images), duration=1000.0 / fps, loop=0)
    else:
        raise RenderError(f"unknown output type {suffix!r}: use .mp4, .gif or .png")
    return out
