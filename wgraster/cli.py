"""Command line: ``wgraster render``, ``wgraster info``."""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import sys
import warnings
from collections.abc import Callable, Iterator
from typing import NoReturn, TypeVar

import numpy as np
import wgpu

from . import __version__
from .camera import Camera, check_size, perspective_matrix
from .device import INSTALL_HINT, NoAdapterError
from .frame import OUTPUTS, image_format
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

T = TypeVar("T")

# Defaults of `render` flags that are None when not given (so that a flag with no effect
# can be told apart and refused).
DEFAULTS = {"up": (0.0, 1.0, 0.0), "fov": 45.0, "pcf": 3, "color": (0.8, 0.8, 0.8),
            "bump_strength": 0.05, "relief_scale": 0.05, "displace_scale": 0.05, "tessellation": 16}


def _default(name: str) -> str:
    v = DEFAULTS[name]
    return ",".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"


# --outputs names: Python's output names, and the short ones (ids = both id outputs)
OUTPUT_CHOICES = {**{name: (name,) for name in OUTPUTS},
                  "ids": ("triangle_id", "instance_id"), "linear": ("color_linear",)}


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (no usage block): main prints it and exits 2."""

    def error(self, message: str) -> NoReturn:
        raise ValueError(f"{message} (see {self.prog} --help)")


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        v = tuple(float(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if len(v) != n or not np.all(np.abs(v) <= np.finfo(np.float32).max):   # also refuses NaN
        raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers in float32 range, got {text!r}")
    return v


def _checked(parse: Callable[[str], T], check: Callable[[T], object]) -> Callable[[str], T]:
    """An argparse type: ``parse`` the text, then let ``check`` (which builds the library
    object that takes the value) refuse it, so that argparse names the flag."""
    def convert(text: str) -> T:
        value = parse(text)
        try:
            check(value)
        except (ValueError, TypeError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return value

    convert.__name__ = parse.__name__   # argparse's "invalid float value: 'x'"
    return convert


def _vector(n: int, what: str) -> Callable[[str], tuple[float, ...]]:
    def vector(text: str) -> tuple[float, ...]:
        return _floats(text, n, what)

    return vector


def _nonzero(v: tuple[float, ...]) -> None:
    if not any(v):
        raise ValueError("must not be zero")


@functools.cache
def _stand_in_map() -> Texture:
    """A 1x1 height map, for checking the scale flags of relief and displacement."""
    return Texture(np.zeros((1, 1)), srgb=False)


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` (an argparse type)."""
    try:
        w, h = (int(t) for t in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}") from None
    try:
        return check_size(w, h)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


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
    p = _Parser(prog="wgraster", description="Headless WGSL compute rasterizer")
    p.add_argument("--version", action="version", version=f"wgraster {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a mesh file, or the built-in demo scene")
    r.add_argument("mesh", nargs="?", help="OBJ / PLY / STL / GLB file; omit for the demo scene")
    r.add_argument("-o", "--output", default="wgraster.png",
                   help="colour image path: .png, or .jpg (no alpha), .tif, .bmp, .webp, ...")
    r.add_argument("--size", type=parse_size, default=None, help="WIDTHxHEIGHT (demo: 800x480, else 640x480)")
    r.add_argument("--eye", type=_vector(3, "eye"))
    r.add_argument("--target", type=_vector(3, "target"))
    r.add_argument("--up", type=_checked(_vector(3, "up"), _nonzero),
                   help=f"camera up vector (default {_default('up')})")
    r.add_argument("--fov", type=_checked(float, lambda v: perspective_matrix(v, 1.0, 1.0, 2.0)),
                   help=f"vertical field of view, degrees (default {_default('fov')})")
    r.add_argument("--light", type=parse_light, action="append", default=[],
                   help="dir:DX,DY,DZ[:I] | point:X,Y,Z[:I] | spot:X,Y,Z:DX,DY,DZ[:I] | "
                        "area:X,Y,Z:DX,DY,DZ:SIZE[:I] | ambient:I (repeatable; replaces the default lights)")
    r.add_argument("--shadows", nargs="?", const=1024, metavar="RES",
                   type=_checked(int, lambda v: Shadow(resolution=v)),
                   help="shadow maps for every light (RES texels per side, default 1024)")
    r.add_argument("--pcf", type=_checked(int, lambda v: Shadow(pcf=v)),
                   help=f"shadow filter width in texels (1 = hard; default {_default('pcf')})")
    r.add_argument("--shading", choices=SHADING_MODES, help="shading mode of the mesh (or all demo objects)")
    r.add_argument("--color", type=_checked(_vector(3, "color"), lambda v: Material(color=v)),
                   help=f"linear RGB base colour of the mesh (default {_default('color')})")
    r.add_argument("--texture", help="diffuse colour texture of the mesh (sRGB image; needs uvs)")
    r.add_argument("--bump", help="bump map (height image, linear) of the mesh")
    r.add_argument("--bump-strength", type=_checked(float, lambda v: Material(bump_strength=v)),
                   help=f"world height of bump value 1 (default {_default('bump_strength')})")
    r.add_argument("--normal-map", help="tangent-space normal map (linear image) of the mesh")
    r.add_argument("--relief", help="height image ray-marched as relief (displacement) mapping")
    r.add_argument("--relief-scale", type=_checked(float, lambda v: Relief(_stand_in_map(), depth=v)),
                   help=f"world depth of relief value 0 (default {_default('relief_scale')})")
    r.add_argument("--displace", help="height image for geometric displacement (tessellated) of the mesh")
    r.add_argument("--displace-scale", type=_checked(float, lambda v: Displacement(_stand_in_map(), scale=v)),
                   help=f"model units of displacement value 1 (default {_default('displace_scale')})")
    r.add_argument("--tessellation", type=_checked(int, lambda v: Displacement(_stand_in_map(), tessellation=v)),
                   help=f"segments per edge for --displace (default {_default('tessellation')})")
    r.add_argument("--outputs", type=_outputs, default=("color",),
                   help="comma list of color, depth, normal, triangle_id and instance_id (or ids for both), "
                        "color_linear (or linear); extras go to OUTPUT_outputs/")
    r.add_argument("--background", type=_checked(_vector(4, "background"), lambda v: Scene(background=v)),
                   default=None, help="sRGB r,g,b,a in [0, 1] (default: the demo's dark blue, opaque)")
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


def _texture(flag: str, path: str | None, srgb: bool) -> Texture | None:
    if path is None:
        return None
    try:
        return Texture(path, srgb=srgb)
    except Exception as exc:   # image decoders raise SyntaxError, OSError, ValueError, EOFError, ...
        raise ValueError(f"{flag} {path}: {exc}") from None


def camera_lights(camera: Camera) -> list[DirectionalLight | AmbientLight]:
    """The default lights of a mesh: a key light from the camera's side, above and to the
    right of it in the camera's own axes (so it follows the camera and its up vector), and
    a dim ambient light."""
    right, up, back = camera.view_matrix[:3, :3]   # the rows: camera axes in world space
    return [DirectionalLight(direction=-(0.4 * right + 0.6 * up + back)), AmbientLight(intensity=0.2)]


def _mesh_scene(args) -> Scene:
    from .demo import BACKGROUND

    if args.relief and args.displace:
        raise ValueError("use either --relief or --displace")
    mesh = Mesh.load(args.mesh)
    scene = Scene(background=BACKGROUND if args.background is None else args.background)
    maps = {"texture": _texture("--texture", args.texture, srgb=True),
            "bump_map": _texture("--bump", args.bump, srgb=False),
            "normal_map": _texture("--normal-map", args.normal_map, srgb=False)}
    height = _texture("--relief" if args.relief else "--displace", args.relief or args.displace, srgb=False)
    if (any(maps.values()) or height is not None) and mesh.uvs is None:
        raise ValueError(f"{args.mesh} has no texture coordinates, so maps cannot be applied")
    scene.add(mesh, material=Material(
        color=args.color, shading=args.shading or "phong", bump_strength=args.bump_strength,
        relief=Relief(height, depth=args.relief_scale) if args.relief else None,
        displacement=Displacement(height, scale=args.displace_scale, tessellation=args.tessellation)
        if args.displace else None, **maps))
    return scene


@contextlib.contextmanager
def _naming(what: str) -> Iterator[None]:
    """Prefix the ValueErrors of the block with ``what`` (the flags they come from)."""
    try:
        yield
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None


def _check_output(path: str, folder: str | None) -> None:
    """Refuse an output path that could not be written, before anything is rendered."""
    if os.path.isdir(path):
        raise ValueError(f"-o/--output: {path} is a directory")
    try:
        image_format(path)
    except ValueError as exc:
        raise ValueError(f"-o/--output: {exc}") from None
    parent = os.path.dirname(path) or "."
    if not os.path.isdir(parent):
        raise ValueError(f"-o/--output: directory {parent} does not exist")
    if folder is not None and os.path.exists(folder) and not os.path.isdir(folder):
        raise ValueError(f"-o/--output: the extra outputs go to {folder}, which is a file")


def _one_line(exc: BaseException) -> str:
    return " ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def cmd_render(args) -> int:
    from .demo import demo_scene
    from .renderer import Renderer

    ignored = ignored_flags(args)
    if ignored:
        raise ValueError("; ".join(ignored))
    folder = os.path.splitext(args.output)[0] + "_outputs" if len(args.outputs) > 1 else None
    _check_output(args.output, folder)
    camera_what = ", ".join(f"--{n}" for n in ("eye", "target", "up", "fov") if getattr(args, n) is not None)
    camera_what = camera_what or "the default camera"
    for name, value in DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if args.mesh:
        scene = _mesh_scene(args)
        centre, radius = scene.bounding_sphere()
        with _naming(camera_what), np.errstate(all="ignore"):   # overflow ends in a clear error
            cam = Camera.framing(centre, radius, *(args.size or (640, 480)), fov_y=args.fov, up=args.up,
                                 margin=1.1, eye=args.eye, target=args.target)
        if not args.light:
            for light in camera_lights(cam):
                scene.add(light)
    else:
        w, h = args.size or (800, 480)
        scene, cam = demo_scene(w, h)
        if args.eye or args.target:
            with _naming(camera_what), np.errstate(all="ignore"):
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
    if folder is not None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            paths = frame.save_outputs(folder)
        for warning in caught:
            print(f"wgraster: warning: {warning.message}", file=sys.stderr)
        for path in paths:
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
    except (ValueError, TypeError, OSError) as exc:
        print(f"wgraster: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except wgpu.GPUError as exc:
        print(f"wgraster: the GPU refused the work: {exc}", file=sys.stderr)
        return 4
