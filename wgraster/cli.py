"""Command line: ``wgraster render``, ``wgraster info``, ``wgraster bench``."""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import wgpu

from .camera import Camera
from .device import INSTALL_HINT, NoAdapterError
from .scene import (
    SHADING_MODES,
    AmbientLight,
    AreaLight,
    DirectionalLight,
    Material,
    Mesh,
    PointLight,
    Scene,
    Shadow,
    SpotLight,
)
from .texture import Texture

OUTPUT_CHOICES = {"color": ("color",), "depth": ("depth",), "normal": ("normal",),
                  "ids": ("triangle_id", "instance_id"), "linear": ("color_linear",)}


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        v = tuple(float(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers") from None
    if len(v) != n:
        raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers, got {text!r}")
    return v


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(t) for t in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}") from None
    return w, h


def parse_light(spec: str):
    """``dir:DX,DY,DZ[:I]``, ``point:X,Y,Z[:I]``, ``spot:X,Y,Z:DX,DY,DZ[:I]``,
    ``area:X,Y,Z:DX,DY,DZ:SIZE[:I]`` (a square of side SIZE), ``ambient:I``."""
    kind, _, rest = spec.partition(":")
    parts = rest.split(":") if rest else []
    try:
        if kind == "ambient" and len(parts) == 1:
            return AmbientLight(intensity=float(parts[0]))
        if kind in ("dir", "directional") and len(parts) in (1, 2):
            return DirectionalLight(direction=_floats(parts[0], 3, "direction"),
                                    intensity=float(parts[1]) if len(parts) == 2 else 1.0)
        if kind == "point" and len(parts) in (1, 2):
            return PointLight(position=_floats(parts[0], 3, "position"),
                              intensity=float(parts[1]) if len(parts) == 2 else 10.0)
        if kind == "spot" and len(parts) in (2, 3):
            return SpotLight(position=_floats(parts[0], 3, "position"),
                             direction=_floats(parts[1], 3, "direction"),
                             intensity=float(parts[2]) if len(parts) == 3 else 10.0)
        if kind == "area" and len(parts) in (3, 4):
            return AreaLight(position=_floats(parts[0], 3, "position"),
                             direction=_floats(parts[1], 3, "direction"), size=float(parts[2]),
                             intensity=float(parts[3]) if len(parts) == 4 else 5.0)
    except (ValueError, argparse.ArgumentTypeError) as exc:
        raise argparse.ArgumentTypeError(f"bad light {spec!r}: {exc}") from None
    raise argparse.ArgumentTypeError(
        f"bad light {spec!r}; use dir:DX,DY,DZ[:I], point:X,Y,Z[:I], spot:X,Y,Z:DX,DY,DZ[:I], "
        "area:X,Y,Z:DX,DY,DZ:SIZE[:I] or ambient:I")


def _outputs(text: str) -> tuple[str, ...]:
    names: list[str] = []
    for t in text.split(","):
        if t not in OUTPUT_CHOICES:
            raise argparse.ArgumentTypeError(f"unknown output {t!r}; choose from {', '.join(OUTPUT_CHOICES)}")
        names += OUTPUT_CHOICES[t]
    return tuple(dict.fromkeys(["color", *names]))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wgraster", description="Headless WGSL compute rasterizer")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a mesh file, or the built-in demo scene")
    r.add_argument("mesh", nargs="?", help="OBJ / PLY / STL / GLB file; omit for the demo scene")
    r.add_argument("-o", "--output", default="wgraster.png", help="colour image path (PNG)")
    r.add_argument("--size", type=_size, default=None, help="WIDTHxHEIGHT (demo: 800x480, else 640x480)")
    r.add_argument("--eye", type=lambda s: _floats(s, 3, "eye"))
    r.add_argument("--target", type=lambda s: _floats(s, 3, "target"))
    r.add_argument("--up", type=lambda s: _floats(s, 3, "up"), default=(0.0, 1.0, 0.0))
    r.add_argument("--fov", type=float, default=45.0, help="vertical field of view, degrees")
    r.add_argument("--light", type=parse_light, action="append", default=[],
                   help="dir:DX,DY,DZ[:I] | point:X,Y,Z[:I] | spot:X,Y,Z:DX,DY,DZ[:I] | "
                        "area:X,Y,Z:DX,DY,DZ:SIZE[:I] | ambient:I (repeatable; replaces the default lights)")
    r.add_argument("--shadows", nargs="?", const=1024, type=int, metavar="RES",
                   help="shadow maps for every light (RES texels per side, default 1024)")
    r.add_argument("--pcf", type=int, default=3, help="shadow filter width in texels (1 = hard)")
    r.add_argument("--shading", choices=SHADING_MODES, help="shading mode of the mesh (or all demo objects)")
    r.add_argument("--color", type=lambda s: _floats(s, 3, "color"), default=(0.8, 0.8, 0.8),
                   help="linear RGB base colour of the mesh")
    r.add_argument("--texture", help="diffuse colour texture of the mesh (sRGB image; needs uvs)")
    r.add_argument("--bump", help="bump map (height image, linear) of the mesh")
    r.add_argument("--bump-strength", type=float, default=0.05, help="world height of bump value 1")
    r.add_argument("--normal-map", help="tangent-space normal map (linear image) of the mesh")
    r.add_argument("--relief", help="height image ray-marched as relief (displacement) mapping")
    r.add_argument("--relief-scale", type=float, default=0.05, help="world depth of relief value 0")
    r.add_argument("--displace", help="height image for geometric displacement (tessellated) of the mesh")
    r.add_argument("--displace-scale", type=float, default=0.05, help="model units of displacement value 1")
    r.add_argument("--tessellation", type=int, default=16, help="segments per edge for --displace")
    r.add_argument("--outputs", type=_outputs, default=("color",),
                   help="comma list of color,depth,normal,ids,linear; extras go to OUTPUT_outputs/")
    r.add_argument("--background", type=lambda s: _floats(s, 4, "background"), default=None,
                   help="sRGB r,g,b,a in [0, 1]")
    r.add_argument("--device", help="cpu, gpu, or part of the adapter name (default: $WGRASTER_DEVICE)")
    r.add_argument("--profile", action="store_true",
                   help="print per-pass timings of a second, warm frame")
    sub.add_parser("info", help="show the Vulkan adapter and the visibility-buffer path")
    b = sub.add_parser("bench", help="benchmark against lavapipe's own raster pipeline", add_help=False)
    b.add_argument("args", nargs=argparse.REMAINDER)
    return p


def _mesh_scene(args) -> tuple[Scene, Camera]:
    mesh = Mesh.load(args.mesh)
    scene = Scene(background=args.background or (0, 0, 0, 0))
    maps = {"texture": Texture(args.texture) if args.texture else None,
            "bump_map": Texture(args.bump, srgb=False) if args.bump else None,
            "normal_map": Texture(args.normal_map, srgb=False) if args.normal_map else None,
            "displacement_map": Texture(args.relief or args.displace, srgb=False)
            if (args.relief or args.displace) else None}
    if args.relief and args.displace:
        raise ValueError("use either --relief or --displace")
    if any(maps.values()) and mesh.uvs is None:
        raise ValueError(f"{args.mesh} has no texture coordinates, so maps cannot be applied")
    scene.add(mesh, material=Material(color=args.color, shading=args.shading or "phong",
                                      bump_strength=args.bump_strength,
                                      displacement_scale=args.displace_scale if args.displace else args.relief_scale,
                                      displacement_mode="geometry" if args.displace else "relief",
                                      tessellation=args.tessellation, **maps))
    lo, hi = scene.bounds()
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    w, h = args.size or (640, 480)
    target = args.target or tuple(centre)
    distance = radius / np.sin(np.radians(args.fov) / 2) * 1.1
    direction = np.array([0.35, 0.35, 1.0]) / np.linalg.norm([0.35, 0.35, 1.0])
    eye = args.eye or tuple(np.asarray(target) + direction * distance)
    d = float(np.linalg.norm(np.subtract(eye, target)))
    cam = Camera.look_at(eye, target, args.up, args.fov, w, h, near=max(d - 2 * radius, d * 1e-3),
                         far=d + 2 * radius)
    if not args.light:
        scene.add(DirectionalLight(direction=(-0.5, -1.0, -0.7)))
        scene.add(AmbientLight(intensity=0.2))
    return scene, cam


def cmd_render(args) -> int:
    from .demo import demo_scene
    from .renderer import Renderer

    if args.mesh:
        scene, cam = _mesh_scene(args)
    else:
        w, h = args.size or (800, 480)
        scene, cam = demo_scene(w, h)
        if args.eye or args.target:
            cam = Camera.look_at(args.eye or (0, 2.2, 7.5), args.target or (0, -0.2, 0), args.up,
                                 args.fov, w, h, near=0.1, far=50)
        if args.shading:
            for node in scene.nodes:
                node.material.shading = args.shading
        if args.light:
            scene.lights.clear()
        if args.background is not None:
            scene.background = args.background
    for light in args.light:
        scene.add(light)
    if args.shadows is not None:
        for light in scene.lights:
            if hasattr(light, "shadow"):
                light.shadow = Shadow(resolution=args.shadows, pcf=args.pcf)
    with Renderer(args.device) as r:
        if args.profile:    # a first frame compiles the pipelines and uploads the scene
            r.render(scene, cam, outputs=args.outputs)
        frame = r.render(scene, cam, outputs=args.outputs, profile=args.profile)
    frame.save(args.output)
    print(f"wrote {args.output} ({cam.width}x{cam.height}, {frame.meta['device']})")
    if len(args.outputs) > 1:
        folder = os.path.splitext(args.output)[0] + "_outputs"
        for path in frame.save_outputs(folder):
            print(f"wrote {path}")
    if args.profile:
        for name, ms in frame.timings.items():
            print(f"  {name:<20} {ms:8.2f} ms")
    return 0


def cmd_info() -> int:
    from .renderer import Renderer

    with Renderer() as r:
        i = r.info
        print(f"adapter:          {i.name}")
        print(f"type / backend:   {i.adapter_type} / {i.backend}")
        print(f"driver:           {i.driver}")
        print(f"visibility path:  {i.visibility_path}")
        print(f"timestamps:       {'timestamp queries' if i.timestamps else 'wall clock only'}")
        print(f"features:         {', '.join(sorted(i.features))}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:
        from .bench import main as bench_main

        return bench_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        if args.command == "render":
            return cmd_render(args)
        return cmd_info()
    except NoAdapterError as exc:
        print(f"wgraster: {exc}", file=sys.stderr)
        if INSTALL_HINT not in str(exc):
            print(INSTALL_HINT, file=sys.stderr)
        return 3
    except (ValueError, TypeError, FileNotFoundError, OSError) as exc:
        print(f"wgraster: error: {exc}", file=sys.stderr)
        return 2
    except wgpu.GPUError as exc:
        print(f"wgraster: the GPU refused the work: {exc}", file=sys.stderr)
        return 4
