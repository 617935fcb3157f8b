"""Canonicalisation: turn a rendered car to the canonical view (Reed & de Freitas 2016, Sec. 4.3).

The object is a procedurally generated car made of primitive MuJoCo geoms (a body box, a cabin
box behind the middle, four cylinder wheels, bright head and dark tail lights, sometimes a
spoiler), its proportions and grey levels drawn from a seed (:func:`car_params`). A view is
the car seen from azimuth ``15 * i`` degrees (``i`` in 0..23; 0 is the front) and elevation
``15 * j`` degrees (``j`` in 0..4, 0-60 degrees), rendered offscreen (``MUJOCO_GL=egl``) at
64x64 and averaged down to a ``(32, 32)`` uint8 grey image. The canonical view is azimuth 0,
elevation 15 degrees.

Rendering is done once per shape set into an in-memory array (:class:`ShapeSet`), so training
never renders: an orthographic camera sees a grid of copies of one car, each rotated by
``Ry(e) Rz(-a)`` (which shows it as a camera at azimuth ``a`` and elevation ``e`` would),
under a light fixed to the camera, so every tile of one image is one view (one render per car;
a car's pixels depend on its seed only). Seen and unseen shapes come from disjoint seed
ranges.

The observation, ``(1024,)`` uint8, is the current view's pixels. ``ACT`` takes
``(direction, 0, 0)``: 0 LEFT (azimuth - 15), 1 RIGHT (azimuth + 15, modulo 360), 2 UP and
3 DOWN (elevation +/- 15, held inside 0-60). The programs (the trace generator):

- ``GOTO``: ``HGOTO`` then ``VGOTO``;
- ``HGOTO``: ``LGOTO`` if the azimuth is in (0, 180], ``RGOTO`` if in (180, 360), else nothing
  (the shorter way round; 180 goes left);
- ``LGOTO`` / ``RGOTO``: ``ACT(LEFT)`` / ``ACT(RIGHT)`` until the azimuth is 0;
- ``VGOTO``: ``UGOTO`` below 15 degrees, ``DGOTO`` above, else nothing;
- ``UGOTO`` / ``DGOTO``: ``ACT(UP)`` / ``ACT(DOWN)`` until the elevation is 15 degrees.

A problem is ``(shape set name, shape index, azimuth index, elevation index)``; its size
("length") is the shortest path to the canonical view in 15-degree steps, 0..15.
"""

from __future__ import annotations

import os

import numpy as np

from lfdkit.programs.npi.errors import NPIError
from lfdkit.programs.npi.trace import NO_ARGS, Trace, Tracer

N_AZ, N_EL = 24, 5
STEP_DEG = 15
TARGET = (0, 1)  # azimuth index, elevation index: 0 and 15 degrees
SIZE = 32
LEFT, RIGHT, UP, DOWN = 0, 1, 2, 3
DIRECTIONS = ("LEFT", "RIGHT", "UP", "DOWN")
SEEN_SEEDS = range(0, 240)
UNSEEN_SEEDS = range(1_000_000, 1_000_060)
_TILE = 2.8      # world units per tile (every car fits inside in every view)
_SUPER = 2       # rendered at SUPER * SIZE pixels per tile, then averaged down
_GRID = 11       # tiles per row and column of one rendered image (one car, 120 views)


def car_params(seed: int) -> dict:
    """Proportions (metres, half-sizes) and grey levels (0-1) of car ``seed``."""
    rng = np.random.default_rng([seed, 7])
    u = rng.uniform
    length = u(0.7, 1.05)
    cabin = length * u(0.3, 0.55)
    # The cabin sits behind the middle, as on most cars: front and back must look different
    # (with a centred cabin the front and back views of a car differ only in its lights).
    shift = -min(length * u(0.15, 0.45), length - cabin)
    p = {"length": length, "width": u(0.3, 0.46), "height": u(0.1, 0.2),
         "wheel": u(0.13, 0.22), "wheel_width": u(0.05, 0.09),
         "cabin_length": cabin, "cabin_height": u(0.08, 0.2),
         "cabin_shift": shift, "cabin_narrow": u(0.75, 0.95),
         "axle": length * u(0.55, 0.8), "body_grey": u(0.45, 0.95),
         "cabin_grey": u(0.1, 0.35), "spoiler": bool(rng.random() < 0.4),
         "lights": u(0.9, 1.0)}
    return p


def _geoms(p: dict) -> list[str]:
    """MJCF geoms of one car in its own frame (x forward, z up, origin at its centre)."""
    L, W, H, r = p["length"], p["width"], p["height"], p["wheel"]
    bottom = -(0.9 * r + 2 * H + 2 * p["cabin_height"]) / 2  # the car spans [bottom, -bottom]
    zb = bottom + r * 0.9 + H  # body centre
    grey = p["body_grey"]
    out = [f'<geom type="box" size="{L:.4f} {W:.4f} {H:.4f}" pos="0 0 {zb:.4f}" '
           f'rgba="{grey:.3f} {grey:.3f} {grey:.3f} 1"/>']
    cg = p["cabin_grey"]
    zc = zb + H + p["cabin_height"]
    out.append(f'<geom type="box" size="{p["cabin_length"]:.4f} {W * p["cabin_narrow"]:.4f} '
               f'{p["cabin_height"]:.4f}" pos="{p["cabin_shift"]:.4f} 0 {zc:.4f}" '
               f'rgba="{cg:.3f} {cg:.3f} {cg:.3f} 1"/>')
    zw = bottom + r
    for x in (p["axle"], -p["axle"]):
        for y in (W, -W):
            out.append(f'<geom type="cylinder" size="{r:.4f} {p["wheel_width"]:.4f}" '
                       f'pos="{x:.4f} {y:.4f} {zw:.4f}" euler="90 0 0" rgba="0.05 0.05 0.05 1"/>')
    lg = p["lights"]
    for y in (W * 0.65, -W * 0.65):
        out.append(f'<geom type="box" size="0.02 {W * 0.25:.4f} {H * 0.4:.4f}" '
                   f'pos="{L:.4f} {y:.4f} {zb + H * 0.3:.4f}" rgba="{lg:.3f} {lg:.3f} 0.9 1"/>')
        out.append(f'<geom type="box" size="0.02 {W * 0.2:.4f} {H * 0.3:.4f}" '
                   f'pos="{-L:.4f} {y:.4f} {zb + H * 0.3:.4f}" rgba="0.5 0.05 0.05 1"/>')
    if p["spoiler"]:
        out.append(f'<geom type="box" size="0.06 {W * 0.9:.4f} 0.015" '
                   f'pos="{-L + 0.06:.4f} 0 {zb + H + 0.12:.4f}" rgba="0.2 0.2 0.2 1"/>')
        out.append(f'<geom type="box" size="0.02 0.02 0.06" pos="{-L + 0.06:.4f} 0 '
                   f'{zb + H + 0.06:.4f}" rgba="0.2 0.2 0.2 1"/>')
    return out


def _quat(az_deg: float, el_deg: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of ``Ry(el) Rz(-az)``: the car as seen from (az, el)."""
    a, e = np.radians(-az_deg) / 2, np.radians(el_deg) / 2
    qz = np.array([np.cos(a), 0.0, 0.0, np.sin(a)])
    qy = np.array([np.cos(e), 0.0, np.sin(e), 0.0])
    w1, x1, y1, z1 = qy
    w2, x2, y2, z2 = qz
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def scene_xml(cars: list[tuple[dict, float, float]], grid: int = _GRID) -> str:
    """MJCF of up to ``grid**2`` cars ``(params, az_deg, el_deg)`` in a grid facing the camera.

    The camera (``"view"``, orthographic, at +x looking along -x, image right = +y) sees tile
    ``k`` at row ``k // grid`` and column ``k % grid``.
    """
    px = grid * SIZE * _SUPER
    bodies = []
    for k, (p, az, el) in enumerate(cars):
        row, col = divmod(k, grid)
        y = (col - (grid - 1) / 2) * _TILE
        z = ((grid - 1) / 2 - row) * _TILE
        q = " ".join(f"{v:.6f}" for v in _quat(az, el))
        bodies.append(f'<body pos="0 {y:.4f} {z:.4f}" quat="{q}">' + "".join(_geoms(p))
                      + "</body>")
    return (f'<mujoco model="npi_cars"><visual><global offwidth="{px}" offheight="{px}"/>'
            '<quality offsamples="0"/>'
            '<headlight ambient="0.35 0.35 0.35" diffuse="0.3 0.3 0.3" specular="0 0 0"/>'
            '</visual><worldbody>'
            '<light directional="true" pos="10 0 0" dir="-1 -0.5 -0.7" diffuse="0.6 0.6 0.6" '
            'specular="0 0 0" castshadow="false"/>'
            f'<camera name="view" pos="20 0 0" xyaxes="0 1 0 0 0 1" '
            f'projection="orthographic" fovy="{grid * _TILE:.4f}"/>'
            + "".join(bodies) + "</worldbody></mujoco>")


def render_views(seeds, progress: bool = False) -> np.ndarray:
    """Every view of every car ``seeds``: ``(n_shapes, 24, 5, 32, 32)`` uint8 grey.

    Deterministic: the same seeds give the same pixels. Needs MuJoCo with an offscreen
    OpenGL back-end (``MUJOCO_GL`` is set to ``egl`` unless already set, before MuJoCo is
    imported).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    seeds = list(seeds)
    out = np.zeros((len(seeds), N_AZ, N_EL, SIZE, SIZE), dtype=np.uint8)
    px = SIZE * _SUPER
    weights = np.array([0.299, 0.587, 0.114], dtype=np.float32)
    chunks = range(len(seeds))
    if progress:
        from tqdm import tqdm

        chunks = tqdm(chunks, desc="render views", unit="car", leave=False)
    renderer = None
    try:
        for s in chunks:
            p = car_params(seeds[s])
            batch = [(s, i, j) for i in range(N_AZ) for j in range(N_EL)]
            xml = scene_xml([(p, STEP_DEG * i, STEP_DEG * j) for _, i, j in batch])
            model = mujoco.MjModel.from_xml_string(xml)
            data = mujoco.MjData(model)
            mujoco.mj_forward(model, data)
            if renderer is not None:
                renderer.close()
            renderer = mujoco.Renderer(model, _GRID * px, _GRID * px)
            renderer.update_scene(data, camera="view")
            img = renderer.render().astype(np.float32) @ weights
            for k, (_, i, j) in enumerate(batch):
                row, col = divmod(k, _GRID)
                tile = img[row * px:(row + 1) * px, col * px:(col + 1) * px]
                tile = tile.reshape(SIZE, _SUPER, SIZE, _SUPER).mean((1, 3))
                out[s, i, j] = np.clip(np.rint(tile), 0, 255).astype(np.uint8)
    finally:
        if renderer is not None:
            renderer.close()
    return out


class ShapeSet:
    """Cars ``seeds`` and all their views, rendered once (lazily) and kept in memory."""

    def __init__(self, name: str, seeds):
        self.name = name
        self.seeds = list(seeds)
        self._views: np.ndarray | None = None

    @property
    def views(self) -> np.ndarray:
        """``(n_shapes, 24, 5, 32, 32)`` uint8, rendered on first use."""
        if self._views is None:
            self._views = render_views(self.seeds)
        return self._views

    def __len__(self) -> int:
        return len(self.seeds)


SHAPE_SETS = {"seen": ShapeSet("seen", SEEN_SEEDS), "unseen": ShapeSet("unseen", UNSEEN_SEEDS)}


class CanonEnv:
    """One car of a :class:`ShapeSet` seen from a pose; ``observe()`` -> (1024,) uint8."""

    domain = "canon"
    programs = ("GOTO", "HGOTO", "LGOTO", "RGOTO", "VGOTO", "UGOTO", "DGOTO")
    obs_sizes: tuple[int, ...] = ()
    image_shape = (1, SIZE, SIZE)
    top = "GOTO"

    def __init__(self, shapes: ShapeSet, shape: int, az: int, el: int):
        if not 0 <= shape < len(shapes):
            raise NPIError(f"shape {shape} is not in shape set {shapes.name!r} "
                           f"(0..{len(shapes) - 1})")
        if not (0 <= az < N_AZ and 0 <= el < N_EL):
            raise NPIError(f"pose (azimuth index {az}, elevation index {el}) is outside "
                           f"0..{N_AZ - 1} x 0..{N_EL - 1}")
        self.shapes, self.shape = shapes, int(shape)
        self.az, self.el = int(az), int(el)
        self.initial = (self.az, self.el)

    def observe(self) -> np.ndarray:
        return self.shapes.views[self.shape, self.az, self.el].reshape(-1)

    def act(self, args: tuple[int, int, int]) -> None:
        """Rotate the view by 15 degrees; an unknown direction does nothing."""
        d = int(args[0])
        if d == LEFT:
            self.az = (self.az - 1) % N_AZ
        elif d == RIGHT:
            self.az = (self.az + 1) % N_AZ
        elif d == UP:
            self.el = min(self.el + 1, N_EL - 1)
        elif d == DOWN:
            self.el = max(self.el - 1, 0)

    def format_act(self, args: tuple[int, int, int]) -> str:
        d = int(args[0])
        return DIRECTIONS[d] if 0 <= d < len(DIRECTIONS) else f"? {args}"

    def canonical(self) -> bool:
        """Whether the view is now the canonical one (azimuth 0, elevation 15 degrees)."""
        return (self.az, self.el) == TARGET


def distance(az: int, el: int) -> int:
    """Shortest path from pose ``(az, el)`` (indices) to the canonical view, in steps."""
    return min(az, N_AZ - az) + abs(el - TARGET[1])


def _goto(t: Tracer, args: tuple) -> None:
    t.call("HGOTO")
    t.call("VGOTO")


def _hgoto(t: Tracer, args: tuple) -> None:
    if 0 < t.env.az <= N_AZ // 2:
        t.call("LGOTO")
    elif t.env.az > N_AZ // 2:
        t.call("RGOTO")


def _vgoto(t: Tracer, args: tuple) -> None:
    if t.env.el < TARGET[1]:
        t.call("UGOTO")
    elif t.env.el > TARGET[1]:
        t.call("DGOTO")


def _repeat(direction: int, done):
    def body(t: Tracer, args: tuple) -> None:
        while not done(t.env):
            t.act((direction, 0, 0))
    return body


BODIES = {"GOTO": _goto, "HGOTO": _hgoto, "VGOTO": _vgoto,
          "LGOTO": _repeat(LEFT, lambda e: e.az == 0),
          "RGOTO": _repeat(RIGHT, lambda e: e.az == 0),
          "UGOTO": _repeat(UP, lambda e: e.el == TARGET[1]),
          "DGOTO": _repeat(DOWN, lambda e: e.el == TARGET[1])}


def canon_trace(env: CanonEnv) -> Trace:
    """The reference trace of ``GOTO`` from ``env``'s pose (``env`` is changed)."""
    return Tracer(env, BODIES).run("GOTO", NO_ARGS)


def sampler(set_name: str):
    """``sample(rng, length)`` for shape set ``set_name``: a random shape and a random pose at
    ``length`` steps from the canonical view (``length=None``: a uniformly random pose)."""
    def sample(rng: np.random.Generator, length: int | None) -> tuple:
        n = len(SHAPE_SETS[set_name])
        if length is None:
            az, el = int(rng.integers(N_AZ)), int(rng.integers(N_EL))
        else:
            poses = [(a, e) for a in range(N_AZ) for e in range(N_EL)
                     if distance(a, e) == length]
            if not poses:
                raise NPIError(f"canonicalisation has no pose {length} steps from the "
                               f"canonical view (0..{distance(N_AZ // 2, N_EL - 1)})")
            az, el = poses[int(rng.integers(len(poses)))]
        return (set_name, int(rng.integers(n)), az, el)
    return sample


def make_env(problem: tuple) -> CanonEnv:
    """The environment of problem ``(set name, shape index, azimuth index, elevation index)``."""
    name, shape, az, el = problem
    return CanonEnv(SHAPE_SETS[name], shape, az, el)
