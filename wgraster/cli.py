"""Command line: ``wgraster render``, ``wgraster batch``, ``wgraster orbit``, ``wgraster info``."""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import re
import sys
import warnings
from collections.abc import Callable, Iterator
from typing import NoReturn, TypeVar

import numpy as np
import wgpu

from . import __version__
from .assets import AssetWarning
from .batch import camera_lights
from .camera import Camera, check_size, perspective_matrix
from .device import INSTALL_HINT, NoAdapterError
from .frame import OUTPUTS, image_format
from .kernels import Pass, shader_variants
from .samples import SAMPLE_COUNTS, check_samples
from .scene import (
    SHADING_MODES,
    AmbientLight,
    AreaLight,
    DirectionalLight,
    Displacement,
    Material,
    PointLight,
    Relief,
    Scene,
    Shadow,
    SpotLight,
)
from .shaders import ShaderError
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


def _pass_flag(text: str) -> Pass:
    """``--pass FILE[:after=PASS|:before=PASS][:grid=GRID]`` as a Pass named by the file."""
    path, *options = text.split(":")
    kw: dict[str, str] = {}
    for option in options:
        key, sep, value = option.partition("=")
        if not sep or key not in ("after", "before", "grid"):
            raise argparse.ArgumentTypeError(f"{text!r}: options are after=PASS, before=PASS and grid=GRID, "
                                             f"not {option!r}")
        kw[key] = value
    name = re.sub(r"\W", "_", os.path.splitext(os.path.basename(path))[0])
    try:
        return Pass(name if re.match(r"[A-Za-z_]", name) else f"pass_{name}", path, **kw)
    except (ValueError, ShaderError) as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _replace_flag(text: str) -> tuple[str, str]:
    """``--replace NAME=FILE``, checked."""
    name, sep, path = text.partition("=")
    if not sep or not path:
        raise argparse.ArgumentTypeError(f"{text!r}: use NAME=FILE, e.g. raster_tile=my_raster.wgsl")
    try:
        shader_variants({name: path})
    except (ValueError, ShaderError) as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return name, path


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wgraster", description="Headless WGSL compute rasterizer")
    p.add_argument("--version", action="version", version=f"wgraster {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render an asset file (a mesh or a scene), or the built-in demo scene")
    r.add_argument("mesh", nargs="?", help="glTF / GLB, OBJ, PLY, STL, ... file (its nodes, materials, and a glTF "
                                           "file's first camera and its lights); omit for the demo scene")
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
    r.add_argument("--shading", choices=SHADING_MODES,
                   help="shading mode of every material of the file (PBR ones become Phong through "
                        "phong_from_pbr), or of all demo objects")
    r.add_argument("--color", type=_checked(_vector(3, "color"), lambda v: Material(color=v)),
                   help="linear RGB base colour of every mesh (this and the other map flags replace the file's "
                        f"materials with one made of them; default {_default('color')})")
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
                        "color_linear (or linear), coverage; extras go to OUTPUT_outputs/")
    r.add_argument("--samples", type=_checked(int, check_samples), default=1,
                   help=f"anti-aliasing samples per pixel, one of {SAMPLE_COUNTS} (default 1)")
    r.add_argument("--background", type=_checked(_vector(4, "background"), lambda v: Scene(background=v)),
                   default=None, help="sRGB r,g,b,a in [0, 1] (default: the demo's dark blue, opaque)")
    r.add_argument("--device", help="cpu, gpu, or part of the adapter name (default: $WGRASTER_DEVICE)")
    r.add_argument("--profile", action="store_true",
                   help="print per-pass timings of a second, warm frame (that recomputes the "
                        "world-space vertices, which frames of an unchanged scene skip)")
    r.add_argument("--pass", dest="passes", type=_pass_flag, action="append", default=[],
                   metavar="FILE[:after=PASS|:before=PASS][:grid=GRID]",
                   help="a WGSL compute pass of one's own (see docs/kernels.md), run after shade or after / before "
                        "PASS, over pixels (or GRID tiles, triangles, vertices), binding wgraster's buffers by "
                        "variable name; timed by --profile under the file's name (repeatable)")
    r.add_argument("--replace", type=_replace_flag, action="append", default=[], metavar="NAME=FILE",
                   help="compile built-in pass or shared module NAME (raster_tile, lighting, ...) from FILE, "
                        "which declares the same bindings (repeatable)")
    sub.add_parser("info", help="show the Vulkan adapter and the visibility-buffer path")
    b = sub.add_parser("batch", help="render the jobs of a JSON-lines job file into one folder per view")
    b.add_argument("jobs", help="job file: one JSON object per line (see docs/batch.md)")
    _batch_flags(b)
    o = sub.add_parser("orbit", help="render views around a mesh (a turntable or a hemisphere) into one folder each")
    o.add_argument("mesh", help="OBJ / PLY / STL / GLB file, or a pickled wgraster.Scene (.pickle)")
    o.add_argument("--views", type=_checked(int, lambda v: Camera.orbit(((0, 0, 0), 1.0), v)), default=36,
                   help="number of views (default 36)")
    o.add_argument("--size", type=parse_size, default=(512, 512), help="WIDTHxHEIGHT (default 512x512)")
    o.add_argument("--elevation", type=_checked(float, lambda v: Camera.orbit(((0, 0, 0), 1.0), 1, elevation=v)),
                   default=20.0, help="degrees above the horizontal plane of the turntable (default 20)")
    o.add_argument("--hemisphere", action="store_true",
                   help="spread the views over the upper hemisphere (0..80 degrees) instead of one circle")
    o.add_argument("--seed", type=int, help="with --hemisphere: random views from this seed (default: a Fibonacci "
                                            "lattice)")
    o.add_argument("--fov", type=_checked(float, lambda v: perspective_matrix(v, 1.0, 1.0, 2.0)), default=45.0,
                   help="vertical field of view, degrees (default 45)")
    o.add_argument("--up", type=_checked(_vector(3, "up"), _nonzero), default=(0.0, 1.0, 0.0),
                   help="the axis the views turn about (default 0,1,0)")
    o.add_argument("--samples", type=_checked(int, check_samples), default=1,
                   help=f"anti-aliasing samples per pixel, one of {SAMPLE_COUNTS} (default 1)")
    _batch_flags(o)
    return p


def _batch_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output directory: DIR/<id>/ per view, DIR/manifest.jsonl")
    p.add_argument("--outputs", type=_outputs, default=None,
                   help="comma list of outputs of jobs that name none (default color,depth,normal,ids)")
    p.add_argument("--workers", type=_checked(int, _not_negative),
                   help="local worker processes (0: this process; default: from the machine's cores), or the "
                        "Dask workers / Ray actors of --scheduler dask / ray")
    p.add_argument("--scheduler", default="local",
                   help="local (default), dask, dask://HOST:PORT, ray or ray://HOST:PORT")
    p.add_argument("--no-resume", dest="resume", action="store_false",
                   help="render every job again, also those whose folder is complete")
    p.add_argument("--previews", action="store_true",
                   help="also save depth_mm.png and normal.png (previews of depth.npy and normal.npy)")
    p.add_argument("--device", help="cpu, gpu, or part of the adapter name (default: $WGRASTER_DEVICE)")


def _not_negative(v: int) -> None:
    if v < 0:
        raise ValueError("must be 0 or more")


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


def _mesh_scene(args, overrides: list[str]) -> Scene:
    """The scene of an asset file (``Scene.load``, ``--shading`` for every material), its
    AssetWarnings printed as the CLI's warnings; the material flags given (``overrides``)
    replace every mesh node's material with one made of them."""
    from .demo import BACKGROUND

    if args.relief and args.displace:
        raise ValueError("use either --relief or --displace")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AssetWarning)
        scene = Scene.load(args.mesh, shading=args.shading)
    for warning in caught:
        print(f"wgraster: warning: {warning.message}", file=sys.stderr)
    scene.background = BACKGROUND if args.background is None else args.background
    if not overrides:
        return scene
    maps = {"texture": _texture("--texture", args.texture, srgb=True),
            "bump_map": _texture("--bump", args.bump, srgb=False),
            "normal_map": _texture("--normal-map", args.normal_map, srgb=False)}
    height = _texture("--relief" if args.relief else "--displace", args.relief or args.displace, srgb=False)
    meshes = [node for node in scene.nodes if node.mesh is not None]
    if (any(maps.values()) or height is not None) and any(node.mesh.uvs is None for node in meshes):
        raise ValueError(f"{args.mesh} has no texture coordinates, so maps cannot be applied")
    material = Material(
        color=args.color, shading=args.shading or "phong", bump_strength=args.bump_strength,
        relief=Relief(height, depth=args.relief_scale) if args.relief else None,
        displacement=Displacement(height, scale=args.displace_scale, tessellation=args.tessellation)
        if args.displace else None, **maps)
    for node in meshes:
        node.material = material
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
    own_camera = camera_what == ""      # no camera flag: a file's camera, else framing
    camera_what = camera_what or "the default camera"
    overrides = [name for name in MESH_FLAGS if getattr(args, name) is not None]
    up = args.up
    for name, value in DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if args.mesh:
        scene = _mesh_scene(args, overrides)
        if own_camera and scene.cameras:
            cam = scene.cameras[0].camera(*(args.size or (None, None)))
        else:
            centre, radius = scene.bounding_sphere()
            with _naming(camera_what), np.errstate(all="ignore"):   # overflow ends in a clear error
                cam = Camera.framing(centre, radius, *(args.size or (640, 480)), fov_y=args.fov,
                                     up=scene.up if up is None else up, margin=1.1, eye=args.eye, target=args.target)
        if args.light:
            scene.lights.clear()
        elif not scene.lights:
            for light in camera_lights(cam, scene):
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
        for p in args.passes:
            r.add_pass(p)
        for name, path in args.replace:
            r.replace_shader(name, path)
        if args.profile:    # a first frame compiles the pipelines and uploads the scene
            r.render(scene, cam, outputs=args.outputs, samples=args.samples)
            r.invalidate()  # the profiled frame does all of a first frame's passes
        frame = r.render(scene, cam, outputs=args.outputs, profile=args.profile, samples=args.samples)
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


def _run_batch(args, jobs: list, errors: list[str]) -> int:
    """``render_many`` for ``batch`` and ``orbit``; exit status 1 when any job failed."""
    from .batch import render_many, scheduler_executor

    with scheduler_executor(args.scheduler, args.workers) as executor:
        outputs = {} if args.outputs is None else {"outputs": args.outputs}
        result = render_many(jobs, args.out, **outputs, resume=args.resume, previews=args.previews,
                             device=args.device, executor=executor,
                             workers=args.workers if executor is None else None)
    for job_id, error in result.failed.items():
        errors.append(f"job {job_id}: {error}")
    for error in errors:
        print(f"wgraster: error: {error}", file=sys.stderr)
    print(f"{result}; manifest: {os.path.join(args.out, 'manifest.jsonl')}")
    if errors:
        print(f"wgraster: {len(errors)} of {len(jobs) + len(errors) - len(result.failed)} jobs failed",
              file=sys.stderr)
    return 1 if errors else 0


def cmd_batch(args) -> int:
    from .batch import read_jobs

    try:
        jobs, errors = read_jobs(args.jobs)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{args.jobs} is not a UTF-8 text file ({exc.reason})") from None
    return _run_batch(args, jobs, [f"{args.jobs}: {e}" for e in errors])


def cmd_orbit(args) -> int:
    from .batch import Job
    from .camera import hemisphere_angles

    if args.seed is not None and not args.hemisphere:
        raise ValueError("--seed needs --hemisphere")
    if not os.path.isfile(args.mesh):
        raise ValueError(f"mesh file not found: {args.mesh}")
    angles = (hemisphere_angles(args.views, args.seed) if args.hemisphere
              else [(360.0 * i / args.views, args.elevation) for i in range(args.views)])
    width, height = args.size
    jobs = [Job(f"view_{i:03d}", os.path.abspath(args.mesh),
                {"azimuth": a, "elevation": e, "width": width, "height": height, "fov_y": args.fov,
                 "up": list(args.up)}, samples=args.samples) for i, (a, e) in enumerate(angles)]
    return _run_batch(args, jobs, [])


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = build_parser().parse_args(argv)
        if args.command == "render":
            return cmd_render(args)
        if args.command == "batch":
            return cmd_batch(args)
        if args.command == "orbit":
            return cmd_orbit(args)
        return cmd_info()
    except NoAdapterError as exc:
        print(f"wgraster: {exc}", file=sys.stderr)
        if INSTALL_HINT not in str(exc):
            print(INSTALL_HINT, file=sys.stderr)
        return 3
    except ShaderError as exc:      # several lines: the preprocessed source around a compile error
        print(f"wgraster: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError) as exc:
        print(f"wgraster: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except wgpu.GPUError as exc:
        print(f"wgraster: the GPU refused the work: {exc}", file=sys.stderr)
        return 4
