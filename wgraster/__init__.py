"""wgraster: a headless rasterizer whose whole pipeline is WGSL compute shaders (wgpu-py)."""

__version__ = "0.1.0"   # first: wgraster.batch imports it while the package initialises

from .assets import AssetWarning, FileCamera
from .batch import BatchResult, Job, read_jobs, render_many
from .camera import Camera
from .device import DeviceInfo, NoAdapterError
from .frame import CONVENTIONS, OUTPUTS, Frame
from .kernels import Buffer, Comparison, Pass
from .materials import phong_from_pbr
from .renderer import Renderer
from .scene import (
    AmbientLight,
    AreaLight,
    DirectionalLight,
    Displacement,
    Material,
    Mesh,
    Node,
    PointLight,
    Relief,
    Scene,
    Shadow,
    SpotLight,
    srgb_colors,
)
from .texture import Texture
from .transforms import rotate, rotate_x, rotate_y, rotate_z, scale, translate

__all__ = [
    "CONVENTIONS", "OUTPUTS", "AmbientLight", "AreaLight", "AssetWarning", "BatchResult", "Buffer", "Camera",
    "Comparison", "DeviceInfo", "DirectionalLight", "Displacement", "FileCamera", "Frame", "Job", "Material", "Mesh",
    "NoAdapterError", "Node",
    "Pass", "PointLight", "Relief", "Renderer", "Scene", "Shadow", "SpotLight", "Texture", "read_jobs", "render_many",
    "phong_from_pbr", "rotate", "rotate_x", "rotate_y", "rotate_z", "scale", "srgb_colors", "translate",
]
