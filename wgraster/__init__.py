"""wgraster: a headless rasterizer whose whole pipeline is WGSL compute shaders (wgpu-py)."""

from .camera import Camera
from .device import DeviceInfo, NoAdapterError
from .frame import CONVENTIONS, OUTPUTS, Frame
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
)
from .texture import Texture
from .transforms import rotate, rotate_x, rotate_y, rotate_z, scale, translate

__all__ = [
    "CONVENTIONS", "OUTPUTS", "AmbientLight", "AreaLight", "Camera", "DeviceInfo", "DirectionalLight", "Displacement",
    "Frame", "Material", "Mesh", "NoAdapterError", "Node", "PointLight", "Relief", "Renderer", "Scene", "Shadow",
    "SpotLight", "Texture",
    "rotate", "rotate_x", "rotate_y", "rotate_z", "scale", "translate",
]
__version__ = "0.1.0"
