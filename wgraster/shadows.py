"""Light cameras for shadow maps.

- directional: an orthographic camera fitted to the bounding sphere of the whole scene. The
  scene's bounds rather than the view's visible part: every caster is in the map whatever
  the camera sees, and the map does not change (or shimmer) when only the camera moves.
- spot: a perspective camera along the spot axis whose field of view covers the outer cone.
- point: six 90-degree perspective cameras (a cube), faces +x, -x, +y, -y, +z, -z.
- area: one perspective camera at the emitter's centre along its normal, 120-degree field of
  view (it emits into a hemisphere; beyond 60 degrees off its axis receivers get little light
  and are treated as unshadowed), filtered by PCSS in the shader.
Near and far planes bracket the scene's bounds as seen from the light.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera, look_at_matrix, orthographic_matrix, perspective_matrix
from .scene import AreaLight, DirectionalLight, PointLight, Scene, SpotLight, direct_lights

CUBE_FACES = (((1, 0, 0), (0, -1, 0)), ((-1, 0, 0), (0, -1, 0)), ((0, 1, 0), (0, 0, 1)),
              ((0, -1, 0), (0, 0, -1)), ((0, 0, 1), (0, -1, 0)), ((0, 0, -1), (0, -1, 0)))


@dataclass
class ShadowView:
    """One shadow map: the light camera, and the world size of one texel (per unit of clip w
    for perspective maps)."""

    camera: Camera
    texel: float
    light: int          # index into the scene's direct (non-ambient) lights


def _up_for(direction: np.ndarray) -> np.ndarray:
    return np.array([1.0, 0.0, 0.0]) if abs(direction[1]) > 0.99 else np.array([0.0, 1.0, 0.0])


def _range_from(eye: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    far = float(np.max(np.linalg.norm(corners - eye, axis=1))) * 1.01
    nearest = float(np.linalg.norm(eye - np.clip(eye, lo, hi)))
    return max(0.9 * nearest, far * 1e-3), far


def shadow_views(scene: Scene) -> list[ShadowView]:
    """Every shadow map the scene's lights ask for, in light order (cube faces in a row)."""
    direct = direct_lights(scene.lights)
    if all(light.shadow is None for light in direct):
        return []       # (before the bounds, which transform every vertex)
    lo, hi = scene.bounds()
    if not np.all(np.isfinite(lo)):
        return []
    centre = (lo + hi) / 2
    # a point-like scene still gets a map: the float32 spacing at its centre, not a fixed floor
    radius = max(float(np.linalg.norm(hi - lo)) / 2, float(np.spacing(np.float32(np.abs(centre).max()))))
    views: list[ShadowView] = []
    for i, light in enumerate(direct):
        s = light.shadow
        if s is None:
            continue
        res = s.resolution
        if isinstance(light, DirectionalLight):
            d = np.asarray(light.direction)
            eye = centre - d * 2 * radius
            cam = Camera(look_at_matrix(eye, centre, _up_for(d)),
                         orthographic_matrix(radius, radius, 0.9 * radius, 3.1 * radius),
                         res, res, 0.9 * radius, 3.1 * radius, orthographic=True)
            views.append(ShadowView(cam, 2 * radius / res, i))
            continue
        eye = np.asarray(light.position, dtype=np.float64)
        near, far = _range_from(eye, lo, hi)
        if isinstance(light, SpotLight | AreaLight):
            d = np.asarray(light.direction)
            fov = min(2 * light.outer_angle + 4.0, 170.0) if isinstance(light, SpotLight) else 120.0
            cam = Camera(look_at_matrix(eye, eye + d, _up_for(d)), perspective_matrix(fov, 1.0, near, far),
                         res, res, near, far)
            views.append(ShadowView(cam, 2 * np.tan(np.radians(fov) / 2) / res, i))
        elif isinstance(light, PointLight):
            for forward, up in CUBE_FACES:
                cam = Camera(look_at_matrix(eye, eye + np.asarray(forward, float), up),
                             perspective_matrix(90.0, 1.0, near, far), res, res, near, far)
                views.append(ShadowView(cam, 2.0 / res, i))
    return views
