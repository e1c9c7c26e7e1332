"""Float64 reference maths for the shading tests: camera rays through pixel centres, ray-sphere
intersection, the illumination model and the sRGB encode. Written from the documented
conventions (``wgraster.CONVENTIONS`` and the ``Material`` docstring), not from the shaders."""

from __future__ import annotations

import numpy as np

import wgraster as wr


def unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] (clamped) -> sRGB bytes (IEC 61966-2-1), rounded to nearest."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.floor(s * 255.0 + 0.5).astype(np.int64)


def pixel_rays(cam: wr.Camera, dx: float = 0.0, dy: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """World-space (origin, unit direction) of the ray through pixel (x + 0.5 + dx, y + 0.5 + dy)
    of every pixel, each (H, W, 3); row 0 is the top of the image (NDC y = +1)."""
    w, h = cam.width, cam.height
    xs = (np.arange(w) + 0.5 + dx) / w * 2.0 - 1.0
    ys = 1.0 - (np.arange(h) + 0.5 + dy) / h * 2.0
    nx, ny = np.meshgrid(xs, ys)
    inv = np.linalg.inv(cam.projection_matrix @ cam.view_matrix)

    def unproject(z: float) -> np.ndarray:
        q = np.stack([nx, ny, np.full_like(nx, z), np.ones_like(nx)], axis=-1) @ inv.T
        return q[..., :3] / q[..., 3:]

    near, far = unproject(0.0), unproject(1.0)
    return near, unit(far - near)


def ray_sphere(origin: np.ndarray, direction: np.ndarray, centre, radius: float) -> np.ndarray:
    """Ray parameter of the nearest intersection in front of the origin; NaN on a miss."""
    oc = origin - np.asarray(centre, dtype=np.float64)
    b = np.sum(oc * direction, axis=-1)
    c = np.sum(oc * oc, axis=-1) - radius * radius
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    return np.where((disc >= 0) & (t > 0), t, np.nan)


def sphere_hit(cam: wr.Camera, centre, radius: float, dx: float = 0.0, dy: float = 0.0):
    """(hit mask, world position, unit outward normal) of the analytic sphere per pixel."""
    o, d = pixel_rays(cam, dx, dy)
    t = ray_sphere(o, d, centre, radius)
    hit = np.isfinite(t)
    p = o + np.where(hit, t, 0.0)[..., None] * d
    n = unit(np.where(hit[..., None], p - np.asarray(centre, dtype=np.float64), 1.0))
    return hit, p, n


def sphere_interior(cam: wr.Camera, centre, radius: float, band_px: float = 1.5):
    """Pixels whose analytic hit/miss is the same at the pixel centre and at every offset of
    +-band_px in x and y: everything except a band about band_px wide around the silhouette."""
    return stable(cam, [(centre, radius)], band_px)


def view_dirs(cam: wr.Camera, p: np.ndarray) -> np.ndarray:
    """Unit direction from surface points towards the viewer."""
    if cam.orthographic:
        return np.broadcast_to(-cam.forward, p.shape)
    return unit(cam.eye - p)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1, keepdims=True)


def smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def incident(light, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit direction towards the light, RGB intensity) arriving at points p (..., 3)."""
    rgb = np.asarray(light.color, dtype=np.float64) * light.intensity
    if isinstance(light, wr.DirectionalLight):
        ldir = np.broadcast_to(-np.asarray(light.direction, dtype=np.float64), p.shape)
        return ldir, np.broadcast_to(rgb, p.shape)
    d = np.asarray(light.position, dtype=np.float64) - p
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    ldir = d / dist
    inten = np.broadcast_to(rgb, p.shape).copy()
    if light.falloff:
        inten = inten / dist ** 2
    if isinstance(light, wr.SpotLight):
        c = _dot(-ldir, unit(light.direction))
        co, ci = np.cos(np.radians(light.outer_angle)), np.cos(np.radians(light.inner_angle))
        cone = (c >= co).astype(np.float64) if ci <= co else smoothstep(co, ci, c)
        inten = inten * cone * np.power(np.maximum(c, 0.0), light.exponent)
    return ldir, inten


def illuminate(mat: wr.Material, lights, p: np.ndarray, n: np.ndarray, v: np.ndarray) -> np.ndarray:
    """I = I_E + K_A I_AL + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i, lights with N.L <= 0
    contributing nothing; p, n (unit), v (unit, towards viewer) are (..., 3)."""
    color = np.asarray(mat.color, dtype=np.float64)
    spec = np.asarray(mat.specular, dtype=np.float64)
    ambient = np.zeros(3)
    for light in lights:
        if isinstance(light, wr.AmbientLight):
            ambient += np.asarray(light.color, dtype=np.float64) * light.intensity
    out = np.broadcast_to(np.asarray(mat.emission, dtype=np.float64) + mat.ka * color * ambient,
                          p.shape).copy()
    for light in lights:
        if isinstance(light, wr.AmbientLight):
            continue
        ldir, inten = incident(light, p)
        ndl = _dot(n, ldir)
        r = 2.0 * ndl * n - ldir
        rv = np.maximum(_dot(v, r), 0.0)
        term = mat.kd * color * ndl + mat.ks * spec * np.power(rv, mat.shininess)
        out += np.where(ndl > 0, term * inten, 0.0)
    return out


def project(cam: wr.Camera, p: np.ndarray) -> np.ndarray:
    """World points (..., 3) -> continuous pixel coordinates (..., 2); the centre of pixel
    (x, y) is at (x + 0.5, y + 0.5), y down."""
    p = np.asarray(p, dtype=np.float64)
    q = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1) @ (
        cam.projection_matrix @ cam.view_matrix).T
    ndc = q[..., :2] / q[..., 3:]
    return np.stack([(ndc[..., 0] + 1) / 2 * cam.width, (1 - ndc[..., 1]) / 2 * cam.height], axis=-1)


def camera_z(cam: wr.Camera, p: np.ndarray) -> np.ndarray:
    """Positive distance of world points along the camera's viewing axis."""
    p = np.asarray(p, dtype=np.float64)
    return -(p @ cam.view_matrix[2, :3] + cam.view_matrix[2, 3])


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere (vertices on the sphere, outward counter-clockwise faces)."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    return unit(np.asarray(ico.vertices)), np.asarray(ico.faces)


def chord_gap(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Largest radial distance between a unit sphere and the faces of a mesh inscribed in it
    (1 - distance of each face's plane from the centre)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    fn = unit(np.cross(b - a, c - a))
    return float(np.max(1.0 - np.abs(np.sum(fn * a, axis=-1))))


def labels(cam: wr.Camera, spheres, dx: float = 0.0, dy: float = 0.0):
    """Index of the nearest of ``spheres`` [(centre, radius), ...] per pixel (-1: none), and
    its ray parameter (inf: none)."""
    o, d = pixel_rays(cam, dx, dy)
    ts = np.stack([ray_sphere(o, d, c, r) for c, r in spheres])
    ts = np.where(np.isnan(ts), np.inf, ts)
    lab = np.where(np.isfinite(ts.min(0)), np.argmin(ts, axis=0), -1)
    return lab, ts.min(0)


def stable(cam: wr.Camera, spheres, band_px: float = 1.5) -> np.ndarray:
    """Pixels whose label (which sphere, or none) is the same at the centre and at offsets of
    +-band_px in x and y: excludes a band around every silhouette and occlusion edge."""
    ref = labels(cam, spheres)[0]
    same = np.ones(ref.shape, bool)
    for dx in (-band_px, 0.0, band_px):
        for dy in (-band_px, 0.0, band_px):
            same &= labels(cam, spheres, dx, dy)[0] == ref
    return same


def render_mesh(renderer: wr.Renderer, mesh: wr.Mesh, material: wr.Material, lights, cam: wr.Camera,
                transform=None, outputs=wr.OUTPUTS) -> wr.Frame:
    """The frame of a scene of one mesh node (``material``, ``transform``) under ``lights``."""
    scene = wr.Scene()
    scene.add(mesh, material, transform=transform)
    for light in lights:
        scene.add(light)
    return renderer.render(scene, cam, outputs=outputs)
