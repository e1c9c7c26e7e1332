"""Cameras: a view matrix (world -> camera, OpenGL-style: x right, y up, looking down -z)
and a projection to WebGPU clip space (z in [0, 1]). The matrices are exactly what the
kernels use."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

MAX_SIZE = 16384  # largest image side in pixels
F32_MAX = float(np.finfo(np.float32).max)   # the matrices reach the GPU as float32


def _vec3(v: ArrayLike, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be three finite numbers, got {v!r}")
    return a


def check_size(width: int, height: int) -> tuple[int, int]:
    """Validate an image size; returns it as ints."""
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError, OverflowError):
        w = h = 0
    if w != width or h != height or not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ValueError(
            f"image size must be whole numbers in 1..{MAX_SIZE}, got {width!r}x{height!r}"
        )
    return w, h


def look_at_matrix(eye: ArrayLike, target: ArrayLike, up: ArrayLike) -> np.ndarray:
    """World -> camera matrix of a camera at ``eye`` looking at ``target``."""
    e, t, u = _vec3(eye, "eye"), _vec3(target, "target"), _vec3(up, "up")
    f = t - e
    if np.linalg.norm(f) == 0:
        raise ValueError("eye and target coincide")
    f /= np.linalg.norm(f)
    s = np.cross(f, u)
    if np.linalg.norm(s) < 1e-12:
        raise ValueError("up vector is parallel to the viewing direction")
    s /= np.linalg.norm(s)
    v = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, v, -f
    m[:3, 3] = -m[:3, :3] @ e
    return m


def perspective_matrix(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Right-handed perspective to WebGPU clip space; ``fov_y`` in degrees."""
    if not (0 < fov_y < 180):
        raise ValueError(f"fov_y must be in (0, 180) degrees, got {fov_y!r}")
    _check_range(near, far)
    f = 1.0 / np.tan(np.radians(fov_y) / 2)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = far / (near - far)
    m[2, 3] = near * far / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic_matrix(half_width: float, half_height: float, near: float, far: float) -> np.ndarray:
    """Parallel projection of the box |x| <= half_width, |y| <= half_height, -far <= z <= -near."""
    if not (half_width > 0 and half_height > 0):
        raise ValueError("orthographic extents must be positive")
    if not (np.isfinite(near) and np.isfinite(far) and far > near):
        raise ValueError(f"need far > near, got near={near!r}, far={far!r}")
    m = np.eye(4)
    m[0, 0] = 1.0 / half_width
    m[1, 1] = 1.0 / half_height
    m[2, 2] = 1.0 / (near - far)
    m[2, 3] = near / (near - far)
    return m


def _check_range(near: float, far: float) -> None:
    if not (np.isfinite(near) and np.isfinite(far) and 0 < near < far):
        raise ValueError(f"need 0 < near < far, got near={near!r}, far={far!r}")


def turn_from_y(up: ArrayLike) -> np.ndarray:
    """The rotation (3x3) taking +y to the unit ``up`` along the shortest arc (Rodrigues'
    formula; a half turn about x for -y): exact for axis-aligned ups, the identity for +y.
    It carries the y-up conventions (front = +z, right = +x) over to any up."""
    u = _vec3(up, "up")
    if np.linalg.norm(u) == 0:
        raise ValueError("up must not be zero")
    u = u / np.linalg.norm(u)
    k = np.cross((0.0, 1.0, 0.0), u)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.diag([1.0, -1.0, -1.0]) if u[1] < -1 + 1e-12 else np.eye(3) + kx + kx @ kx / (1 + u[1])


def view_direction(turn: np.ndarray, azimuth: float, elevation: float) -> np.ndarray:
    """The unit direction from a target to an eye at ``azimuth`` degrees about up (0 = front,
    90 = right: counter-clockwise seen from above) and ``elevation`` degrees above the
    horizontal plane, in the frame that ``turn`` (``turn_from_y``) gives."""
    a, e = np.radians(azimuth), np.radians(elevation)
    return turn @ np.array([np.cos(e) * np.sin(a), np.sin(e), np.cos(e) * np.cos(a)])


class Bounded(Protocol):
    """Anything with a bounding sphere to frame, such as a ``Scene``."""

    def bounding_sphere(self) -> tuple[np.ndarray, float]: ...


def _sphere_of(target: Bounded | tuple[ArrayLike, float]) -> tuple[np.ndarray, float]:
    """(centre, radius) of a ``Scene`` (its bounding sphere) or of a (centre, radius) pair."""
    if hasattr(target, "bounding_sphere"):
        return target.bounding_sphere()
    try:
        centre, radius = target
    except (TypeError, ValueError):
        raise TypeError(f"expected a Scene or a (centre, radius) pair, got {type(target).__name__}") from None
    return _vec3(centre, "centre"), float(radius)


def _elevation(value: float, what: str) -> float:
    e = float(value)
    if not -90 < e < 90:
        raise ValueError(f"{what} must be in (-90, 90) degrees (at a pole, up is the viewing direction), "
                         f"got {value!r}")
    return e


def _count(n: int) -> int:
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"n must be a positive whole number of views, got {n!r}")
    return int(n)


GOLDEN_ANGLE = 180.0 * (3.0 - np.sqrt(5.0))     # degrees: the Fibonacci lattice's azimuth step


def hemisphere_angles(n: int, seed: int | None = None, min_elevation: float = 0.0,
                      max_elevation: float = 80.0) -> list[tuple[float, float]]:
    """``n`` (azimuth, elevation) pairs in degrees spread evenly by area over the band of a
    hemisphere between the two elevations (the height along up is uniform: Archimedes'
    hat-box theorem). ``seed=None``: a Fibonacci lattice (even spacing, no randomness); an
    integer: independent uniform samples from ``numpy.random.default_rng(seed)``."""
    n = _count(n)
    lo, hi = _elevation(min_elevation, "min_elevation"), _elevation(max_elevation, "max_elevation")
    if lo > hi:
        raise ValueError(f"min_elevation {min_elevation!r} is above max_elevation {max_elevation!r}")
    z_lo, z_hi = np.sin(np.radians(lo)), np.sin(np.radians(hi))
    if seed is None:
        z = z_lo + (np.arange(n) + 0.5) / n * (z_hi - z_lo)
        azimuth = (GOLDEN_ANGLE * np.arange(n)) % 360.0
    else:
        rng = np.random.default_rng(seed)
        z = rng.uniform(z_lo, z_hi, n)
        azimuth = rng.uniform(0.0, 360.0, n)
    return [(float(a), float(e)) for a, e in zip(azimuth, np.degrees(np.arcsin(z)), strict=True)]


# OpenCV camera axes (x right, y down, z forward) <-> OpenGL camera axes (x right, y up, -z).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def _matrix(value: ArrayLike, what: str) -> np.ndarray:
    """A camera matrix as a (4, 4) float64 array whose entries float32 holds."""
    try:
        m = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        m = np.zeros(0)
    if m.size != 16:
        raise ValueError(f"the camera's {what} must be a 4x4 matrix, got shape {m.shape}")
    if not np.all(np.abs(m) <= F32_MAX):
        raise ValueError("camera matrices must be finite (within float32 range)")
    return m if m.shape == (4, 4) else m.reshape(4, 4)


@dataclass
class Camera:
    """A pinhole or parallel camera.

    ``view_matrix`` maps world to camera coordinates (camera looks down -z);
    ``projection_matrix`` maps camera coordinates to WebGPU clip space.
    Assigning a field re-runs ``validate()`` (a bad value raises and is not kept): the image
    size sizes buffers before anything else is encoded. The renderer also re-validates the
    camera at every render, for matrices edited in place.
    """

    view_matrix: np.ndarray
    projection_matrix: np.ndarray
    width: int
    height: int
    near: float
    far: float
    orthographic: bool = False

    def __post_init__(self) -> None:
        self.validate()
        object.__setattr__(self, "_validated", True)

    def __setattr__(self, name: str, value) -> None:
        if name not in _CAMERA_FIELDS or not self.__dict__.get("_validated"):  # __init__: __post_init__ validates
            object.__setattr__(self, name, value)
            return
        old = self.__dict__.get(name)
        object.__setattr__(self, name, value)
        try:
            self.validate()
        except Exception:
            object.__setattr__(self, name, old)
            raise

    def validate(self) -> None:
        """Check and normalise the fields (size as ints, matrices as (4, 4) float64 arrays
        whose entries float32 holds, near and far as floats); idempotent."""
        width, height = check_size(self.width, self.height)
        view = _matrix(self.view_matrix, "view_matrix")
        projection = _matrix(self.projection_matrix, "projection_matrix")
        try:
            near, far = float(self.near), float(self.far)
        except (TypeError, ValueError):
            near = far = np.nan
        if not (abs(near) <= F32_MAX and abs(far) <= F32_MAX):
            raise ValueError(f"camera near and far must be finite numbers, got {self.near!r}, {self.far!r}")
        # written past __setattr__, which would validate again
        self.__dict__.update(width=width, height=height, view_matrix=view, projection_matrix=projection,
                             near=near, far=far)

    @classmethod
    def look_at(cls, eye: ArrayLike, target: ArrayLike = (0, 0, 0), up: ArrayLike = (0, 1, 0),
                fov_y: float = 45.0, width: int = 640, height: int = 480,
                near: float = 0.1, far: float = 100.0) -> Camera:
        """Perspective camera at ``eye`` looking at ``target``; ``fov_y`` is the vertical field
        of view in degrees."""
        w, h = check_size(width, height)
        return cls(look_at_matrix(eye, target, up), perspective_matrix(fov_y, w / h, near, far),
                   w, h, near, far)

    @classmethod
    def framing(cls, centre: ArrayLike, radius: float, width: int = 640, height: int = 480, *,
                fov_y: float = 45.0, direction: ArrayLike | None = None,
                up: ArrayLike = (0, 1, 0), margin: float = 1.0, eye: ArrayLike | None = None,
                target: ArrayLike | None = None) -> Camera:
        """Perspective camera that shows the sphere (``centre``, ``radius``), for example
        ``Scene.bounding_sphere()``: it looks at ``target`` (default the centre) from ``eye``
        (default: from the target along ``direction``, at ``margin`` times the distance
        where the sphere just fits the narrower of the vertical and horizontal fields of
        view); the near and far planes bracket the sphere. The default ``direction`` is
        front, right and above relative to ``up``: (0.35, 0.45, 1) for y-up, turned with
        ``up`` otherwise (shortest arc from +y; (0.35, -1, 0.45) for z-up)."""
        c = _vec3(centre, "centre")
        r = float(radius)
        if not (np.isfinite(r) and r > 0 and margin > 0):
            raise ValueError(f"framing needs a positive radius and margin, got {radius!r}, {margin!r}")
        w, h = check_size(width, height)
        t = c if target is None else _vec3(target, "target")
        if eye is None:
            half = min(np.radians(fov_y) / 2, np.arctan(np.tan(np.radians(fov_y) / 2) * w / h))
            if direction is None:
                d = turn_from_y(up) @ np.array([0.35, 0.45, 1.0])
            else:
                d = _vec3(direction, "direction")
            if np.linalg.norm(d) == 0:
                raise ValueError("direction must not be zero")
            eye = t + d / np.linalg.norm(d) * margin * r / np.sin(half)
        dist = float(np.linalg.norm(_vec3(eye, "eye") - c))
        near = max(dist - r, 1e-3 * max(dist, r)) * 0.5
        return cls.look_at(eye, t, up, fov_y, w, h, near=near, far=(dist + r) * 2)

    @classmethod
    def orbit(cls, target: Bounded | tuple[ArrayLike, float], n: int = 36, *, elevation: float = 20.0,
              start: float = 0.0, width: int = 640, height: int = 480, fov_y: float = 45.0,
              up: ArrayLike = (0, 1, 0), margin: float = 1.1) -> list[Camera]:
        """A turntable: ``n`` cameras at azimuths ``start + 360 * i / n`` degrees about ``up``
        (0 = front: +z for y-up; 90 = right: +x; counter-clockwise seen from above), all at
        ``elevation`` degrees above the horizontal plane, each ``framing`` the bounding
        sphere of ``target`` (a ``Scene``, or a (centre, radius) pair) with ``margin``."""
        n, e = _count(n), _elevation(elevation, "elevation")
        centre, radius = _sphere_of(target)
        turn = turn_from_y(up)
        return [cls.framing(centre, radius, width, height, fov_y=fov_y, up=up, margin=margin,
                            direction=view_direction(turn, start + 360.0 * i / n, e)) for i in range(n)]

    @classmethod
    def hemisphere(cls, target: Bounded | tuple[ArrayLike, float], n: int, *, seed: int | None = None,
                   min_elevation: float = 0.0, max_elevation: float = 80.0, width: int = 640,
                   height: int = 480, fov_y: float = 45.0, up: ArrayLike = (0, 1, 0),
                   margin: float = 1.1) -> list[Camera]:
        """``n`` cameras spread over the band of the upper hemisphere (about ``up``) between
        ``min_elevation`` and ``max_elevation`` degrees (``hemisphere_angles``: a Fibonacci
        lattice for ``seed=None``, else uniform samples from that seed), each ``framing`` the
        bounding sphere of ``target`` with ``margin``. The same arguments give the same
        cameras."""
        angles = hemisphere_angles(n, seed, min_elevation, max_elevation)
        centre, radius = _sphere_of(target)
        turn = turn_from_y(up)
        return [cls.framing(centre, radius, width, height, fov_y=fov_y, up=up, margin=margin,
                            direction=view_direction(turn, a, e)) for a, e in angles]

    @classmethod
    def from_dict(cls, data: dict) -> Camera:
        """The camera that ``to_dict()`` describes (its matrices, size, near/far and kind);
        other keys are ignored. A missing field raises ``ValueError`` naming it."""
        missing = [k for k in ("view_matrix", "projection_matrix", "width", "height", "near", "far") if k not in data]
        if missing:
            raise ValueError(f"a camera dictionary needs {', '.join(missing)}")
        return cls(np.asarray(data["view_matrix"], np.float64), np.asarray(data["projection_matrix"], np.float64),
                   data["width"], data["height"], data["near"], data["far"], bool(data.get("orthographic", False)))

    @classmethod
    def orthographic_look_at(cls, eye: ArrayLike, target: ArrayLike = (0, 0, 0),
                             up: ArrayLike = (0, 1, 0), height_extent: float = 2.0,
                             width: int = 640, height: int = 480, near: float = 0.1,
                             far: float = 100.0) -> Camera:
        """Parallel projection; ``height_extent`` is the world-space height of the view."""
        w, h = check_size(width, height)
        hh = height_extent / 2
        return cls(look_at_matrix(eye, target, up), orthographic_matrix(hh * w / h, hh, near, far),
                   w, h, near, far, orthographic=True)

    @classmethod
    def from_cop_vrp(cls, cop: ArrayLike, vrp: ArrayLike, vup: ArrayLike, d: float = 1.0,
                     fov_y: float | None = None, h: float | None = None, width: int = 640,
                     height: int = 480, near: float = 0.1, far: float = 100.0) -> Camera:
        """The camera of Bouatouch's course (Basic Computer Graphics): centre of projection COP
        (the eye), view reference point VRP (the target), view-up vector VUP, focal distance
        ``d`` and either the field of view ``fov_y`` (degrees) or the half-height
        ``h = tan(fov_y / 2) * d`` of the screen window."""
        if (fov_y is None) == (h is None):
            raise ValueError("give exactly one of fov_y or h")
        if not d > 0:
            raise ValueError(f"focal distance d must be positive, got {d!r}")
        if fov_y is None:
            fov_y = float(np.degrees(2 * np.arctan(h / d)))
        return cls.look_at(cop, vrp, vup, fov_y, width, height, near, far)

    @classmethod
    def from_intrinsics(cls, K: ArrayLike, width: int, height: int, pose: ArrayLike | None = None,
                        near: float = 0.1, far: float = 100.0) -> Camera:
        """OpenCV pinhole camera. ``K`` is the 3x3 intrinsic matrix in pixels with the centre of
        the top-left pixel at (0, 0); ``pose`` is the 4x4 camera-to-world matrix in OpenCV axes
        (x right, y down, z forward); identity when omitted."""
        w, h = check_size(width, height)
        k = np.asarray(K, dtype=np.float64).reshape(3, 3)
        _check_range(near, far)
        fx, s, cx, fy, cy = k[0, 0], k[0, 1], k[0, 2], k[1, 1], k[1, 2]
        if not (fx > 0 and fy > 0):
            raise ValueError("K must have positive focal lengths")
        pose_m = np.eye(4) if pose is None else np.asarray(pose, dtype=np.float64).reshape(4, 4)
        view = _CV_TO_GL @ np.linalg.inv(pose_m)
        # Pixel centre (u, v) in OpenCV is at (u + 0.5, v + 0.5) in wgraster's convention.
        proj = np.zeros((4, 4))
        proj[0, 0] = 2 * fx / w
        proj[0, 1] = -2 * s / w
        proj[0, 2] = 1 - 2 * (cx + 0.5) / w
        proj[1, 1] = 2 * fy / h
        proj[1, 2] = 2 * (cy + 0.5) / h - 1
        proj[2, 2] = far / (near - far)
        proj[2, 3] = near * far / (near - far)
        proj[3, 2] = -1.0
        return cls(view, proj, w, h, near, far)

    @property
    def eye(self) -> np.ndarray:
        """Camera position in world space."""
        return np.linalg.inv(self.view_matrix)[:3, 3]

    @property
    def forward(self) -> np.ndarray:
        """Unit viewing direction in world space."""
        f = -self.view_matrix[2, :3]
        return f / np.linalg.norm(f)

    @property
    def intrinsics(self) -> np.ndarray:
        """OpenCV K matrix of a perspective camera (top-left pixel centre at (0, 0))."""
        if self.orthographic:
            raise ValueError("an orthographic camera has no pinhole intrinsics")
        p, w, h = self.projection_matrix, self.width, self.height
        fx, fy = p[0, 0] * w / 2, p[1, 1] * h / 2
        cx = (1 - p[0, 2]) * w / 2 - 0.5
        cy = (1 + p[1, 2]) * h / 2 - 0.5
        return np.array([[fx, -p[0, 1] * w / 2, cx], [0, fy, cy], [0, 0, 1.0]])

    def to_dict(self) -> dict:
        """The camera as JSON-ready data (both pose conventions, K, near/far, size)."""
        cam_to_world_gl = np.linalg.inv(self.view_matrix)
        d = {
            "width": self.width, "height": self.height, "near": self.near, "far": self.far,
            "orthographic": self.orthographic,
            "view_matrix": self.view_matrix.tolist(),
            "projection_matrix": self.projection_matrix.tolist(),
            "cam_to_world_opengl": cam_to_world_gl.tolist(),
            "cam_to_world_opencv": (cam_to_world_gl @ _CV_TO_GL).tolist(),
        }
        if not self.orthographic:
            d["K"] = self.intrinsics.tolist()
        return d


_CAMERA_FIELDS = frozenset(f.name for f in fields(Camera))
