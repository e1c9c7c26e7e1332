"""Command line: ``wgraster render``, ``wgraster info``."""

from __future__ import annotations

import argparse
import os
import sys

import wgpu

from .camera import Camera
from .device import INSTALL_HINT, NoAdapterError
from .scene import (
    SHADING_MODES,
    AmbientLight,
    AreaLight,
    DirectionalLight,
    Displacement,
    Material,
    Mesh,
    PointLight,
    Relief,
    Scene,
    Shadow,
    SpotLight,
)
from .texture import Texture

# Defaults of `render` flags that are None when not given (so that a flag with no effect
# can be told apart and refused).
DEFAULTS = {"up": (0.0, 1.0, 0.0), "fov": 45.0, "pcf": 3, "color": (0.8, 0.8, 0.8),
            "bump_strength": 0.05, "relief_scale": 0.05, "displace_scale": 0.05, "tessellation": 16}


def _default(name: str) -> str:
    v = DEFAULTS[name]
    return ",".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"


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


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` (an argparse type)."""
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
    r.add_argument("--size", type=parse_size, default=None, help="WIDTHxHEIGHT (demo: 800x480, else 640x480)")
    r.add_argument("--eye", type=lambda s: _floats(s, 3, "eye"))
    r.add_argument("--target", type=lambda s: _floats(s, 3, "target"))
    r.add_argument("--up", type=lambda s: _floats(s, 3, "up"), help=f"camera up vector (default {_default('up')})")
    r.add_argument("--fov", type=float, help=f"vertical field of view, degrees (default {_default('fov')})")
    r.add_argument("--light", type=parse_light, action="append", default=[],
                   help="dir:DX,DY,DZ[:I] | point:X,Y,Z[:I] | spot:X,Y,Z:DX,DY,DZ[:I] | "
                        "area:X,Y,Z:DX,DY,DZ:SIZE[:I] | ambient:I (repeatable; replaces the default lights)")
    r.add_argument("--shadows", nargs="?", const=1024, type=int, metavar="RES",
                   help="shadow maps for every light (RES texels per side, default 1024)")
    r.add_argument("--pcf", type=int, help=f"shadow filter width in texels (1 = hard; default {_default('pcf')})")
    r.add_argument("--shading", choices=SHADING_MODES, help="shading mode of the mesh (or all demo objects)")
    r.add_argument("--color", type=lambda s: _floats(s, 3, "color"),
                   help=f"linear RGB base colour of the mesh (default {_default('color')})")
    r.add_argument("--texture", help="diffuse colour texture of the mesh (sRGB image; needs uvs)")
    r.add_argument("--bump", help="bump map (height image, linear) of the mesh")
    r.add_argument("--bump-strength", type=float,
                   help=f"world height of bump value 1 (default {_default('bump_strength')})")
    r.add_argument("--normal-map", help="tangent-space normal map (linear image) of the mesh")
    r.add_argument("--relief", help="height image ray-marched as relief (displacement) mapping")
    r.add_argument("--relief-scale", type=float,
                   help=f"world depth of relief value 0 (default {_default('relief_scale')})")
    r.add_argument("--displace", help="height image for geometric displacement (tessellated) of the mesh")
    r.add_argument("--displace-scale", type=float,
                   help=f"model units of displacement value 1 (default {_default('displace_scale')})")
    r.add_argument("--tessellation", type=int,
                   help=f"segments per edge for --displace (default {_default('tessellation')})")
    r.add_argument("--outputs", type=_outputs, default=("color",),
                   help="comma list of color,depth,normal,ids,linear; extras go to OUTPUT_outputs/")
    r.add_argument("--background", type=lambda s: _floats(s, 4, "background"), default=None,
                   help="sRGB r,g,b,a in [0, 1]")
    r.add_argument("--device", help="cpu, gpu, or part of the adapter name (default: $WGRASTER_DEVICE)")
    r.add_argument("--profile", action="store_true",
                   help="print per-pass timings of a second, warm frame (that recomputes the "
                        "world-space vertices, which frames of an unchanged scene skip)")
    sub.add_parser("info", help="show the Vulkan adapter and the visibility-buffer path")
    return p


# Flags of a mesh file's material, and the flags that only matter alongside another one.
MESH_FLAGS = ("color", "texture", "bump", "bump_strength", "normal_map", "relief", "relief_scale",
              "displace", "displace_scale", "tessellation")
NEEDS = {"bump_strength": "bump", "relief_scale": "relief", "displace_scale": "displace",
         "tessellation": "displace", "pcf": "shadows"}


def ignored_flags(args: argparse.Namespace) -> list[str]:
    """Why each flag given on this command line would have no effect (none: all count)."""
    def flag(name: str) -> str:
        return "--" + name.replace("_", "-")

    def given(name: str) -> bool:
        return getattr(args, name) is not None

    why = [f"{flag(n)} needs {flag(d)}" for n, d in NEEDS.items() if given(n) and not given(d)]
    if not args.mesh:
        why = [f"{flag(n)} applies to a mesh file only" for n in MESH_FLAGS if given(n)] + why
        if not (args.eye or args.target):
            why += [f"{flag(n)} needs --eye or --target with the demo scene" for n in ("up", "fov") if given(n)]
    return list(dict.fromkeys(why))


def _mesh_scene(args) -> tuple[Scene, Camera]:
    if args.relief and args.displace:
        raise ValueError("use either --relief or --displace")
    mesh = Mesh.load(args.mesh)
    scene = Scene(background=args.background or (0, 0, 0, 0))
    maps = {"texture": Texture(args.texture) if args.texture else None,
            "bump_map": Texture(args.bump, srgb=False) if args.bump else None,
            "normal_map": Texture(args.normal_map, srgb=False) if args.normal_map else None}
    height = Texture(args.relief or args.displace, srgb=False) if (args.relief or args.displace) else None
    if (any(maps.values()) or height is not None) and mesh.uvs is None:
        raise ValueError(f"{args.mesh} has no texture coordinates, so maps cannot be applied")
    scene.add(mesh, material=Material(
        color=args.color, shading=args.shading or "phong", bump_strength=args.bump_strength,
        relief=Relief(height, depth=args.relief_scale) if args.relief else None,
        displacement=Displacement(height, scale=args.displace_scale, tessellation=args.tessellation)
        if args.displace else None, **maps))
    centre, radius = scene.bounding_sphere()
    w, h = args.size or (640, 480)
    cam = Camera.framing(centre, radius, w, h, fov_y=args.fov, direction=(0.35, 0.35, 1.0),
                         up=args.up, margin=1.1, eye=args.eye, target=args.target)
    if not args.light:
        scene.add(DirectionalLight(direction=(-0.5, -1.0, -0.7)))
        scene.add(AmbientLight(intensity=0.2))
    return scene, cam


def cmd_render(args) -> int:
    from .demo import demo_scene
    from .renderer import Renderer

    ignored = ignored_flags(args)
    if ignored:
        raise ValueError("; ".join(ignored))
    for name, value in DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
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
            r.invalidate()  # the profiled frame does all of a first frame's passes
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
    try:
        args = build_parser().parse_args(argv)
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
