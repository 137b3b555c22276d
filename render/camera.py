"""Camera and light: ``--view AZIMUTH,ELEVATION[,DISTANCE]``, ``--fov``, ``--light AZIMUTH,ELEVATION``.

World frame: ``+Y`` up. A direction of azimuth ``az`` and elevation ``el`` (degrees) is
``(cos el · sin az, sin el, cos el · cos az)``: azimuth 0 looks from ``+Z``, 90 from ``+X``; elevation 90
from straight above. The camera sits at ``centre + distance · radius · dir`` looking at the centre of
the model's bounding box (``radius`` the bounding radius); the light is directional, *towards* the light.
Matrices are ``(4, 4) float32`` row-major numpy arrays for column vectors (``clip = P @ V @ world``);
pass ``M.T`` bytes to GLSL (column-major).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from path_detail.encode.errors import InputError
from path_detail.encode.tolerances import DEFAULT_FOV, DEFAULT_LIGHT, DEFAULT_VIEW


def direction(azimuth: float, elevation: float) -> np.ndarray:
    """Unit vector ``(3,) float64`` for azimuth / elevation in degrees (module convention)."""
    a, e = math.radians(azimuth), math.radians(elevation)
    return np.array([math.cos(e) * math.sin(a), math.sin(e), math.cos(e) * math.cos(a)])


def _floats(text: str, option: str, counts: tuple[int, ...]) -> list[float]:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in counts or not all(math.isfinite(v) for v in values):
        shape = " or ".join({2: "AZ,EL", 3: "AZ,EL,DIST"}[c] for c in counts)
        raise InputError(f"{option} {text!r}: expected {shape} (degrees)")
    return values


def parse_view(text: str | None) -> tuple[float, float, float]:
    """``"AZ,EL[,DIST]"`` → ``(az, el, dist)``; elevation in [-90, 90], distance > 0 (bounding radii)."""
    if text is None:
        return DEFAULT_VIEW
    values = _floats(text, "--view", (2, 3))
    az, el = values[0], values[1]
    dist = values[2] if len(values) == 3 else DEFAULT_VIEW[2]
    if not -90.0 <= el <= 90.0:
        raise InputError(f"--view {text!r}: elevation must be within [-90, 90] degrees", location="--view")
    if dist <= 0.0:
        raise InputError(f"--view {text!r}: distance must be > 0 (multiples of the bounding radius)", location="--view")
    return az, el, dist


def parse_light(text: str | None) -> tuple[float, float]:
    """``"AZ,EL"`` → ``(az, el)`` in degrees."""
    if text is None:
        return DEFAULT_LIGHT
    az, el = _floats(text, "--light", (2,))
    if not -90.0 <= el <= 90.0:
        raise InputError(f"--light {text!r}: elevation must be within [-90, 90] degrees", location="--light")
    return az, el


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` (or one number for a square) → ``(w, h)``, each in [1, 16384]."""
    parts = text.lower().split("x")
    try:
        dims = [int(p) for p in parts]
    except ValueError:
        dims = []
    if len(dims) == 1:
        dims = dims * 2
    if len(dims) != 2 or not all(1 <= d <= 16384 for d in dims):
        raise InputError(f"--size {text!r}: expected WxH with 1 <= W, H <= 16384", location="--size")
    return dims[0], dims[1]


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """World → view matrix (camera looks down ``-Z``). ``up`` defaults to ``+Y`` (``-Z`` when looking
    straight down, ``+Z`` straight up)."""
    f = target - eye
    f = f / np.linalg.norm(f)
    if up is None:
        up = np.array([0.0, 1.0, 0.0])
        if abs(f[1]) > 0.9999:
            up = np.array([0.0, 0.0, -1.0 if f[1] < 0 else 1.0])
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (vertical field of view in degrees)."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


@dataclass(frozen=True)
class Camera:
    """A perspective camera. ``eye``, ``target`` ``(3,)`` world; ``fov`` vertical, degrees."""

    eye: np.ndarray
    target: np.ndarray
    fov: float
    width: int
    height: int
    near: float
    far: float

    @property
    def view(self) -> np.ndarray:
        return look_at(self.eye, self.target)

    @property
    def projection(self) -> np.ndarray:
        return perspective(self.fov, self.width / self.height, self.near, self.far)

    @property
    def view_projection(self) -> np.ndarray:
        return self.projection @ self.view

    def ray(self, px: float, py: float) -> tuple[np.ndarray, np.ndarray]:
        """World ray ``(origin, unit direction)`` through pixel coordinates ``(px, py)`` (``py`` down,
        pixel centres at ``+0.5``)."""
        x = 2 * px / self.width - 1
        y = 1 - 2 * py / self.height
        inv = np.linalg.inv(self.view_projection)
        p = inv @ np.array([x, y, 1.0, 1.0])
        d = p[:3] / p[3] - self.eye
        return self.eye.copy(), d / np.linalg.norm(d)


def orbit_camera(
    centre: np.ndarray,
    radius: float,
    view: tuple[float, float, float] = DEFAULT_VIEW,
    fov: float = DEFAULT_FOV,
    size: tuple[int, int] = (512, 512),
) -> Camera:
    """Camera at ``view = (az, el, dist)`` around ``centre``, ``dist`` in bounding radii."""
    if not 1.0 <= fov <= 170.0:
        raise InputError(f"--fov {fov}: must be within [1, 170] degrees", location="--fov")
    az, el, dist = view
    distance = dist * radius
    eye = np.asarray(centre, dtype=np.float64) + distance * direction(az, el)
    near = max(distance - 1.5 * radius, distance * 1e-3, 1e-4)
    far = distance + 1.5 * radius
    return Camera(eye, np.asarray(centre, dtype=np.float64), fov, size[0], size[1], near, far)
