"""wgraster: a headless rasterizer whose whole pipeline is WGSL compute shaders (wgpu-py)."""

from .camera import Camera
from .device import DeviceInfo, NoAdapterError
from .frame import CONVENTIONS, Frame
from .renderer import OUTPUTS, Renderer
from .scene import AmbientLight, AreaLight, DirectionalLight, Material, Mesh, Node, PointLight, Scene, Shadow, SpotLight
from .texture import Texture
from .transforms import rotate, rotate_x, rotate_y, rotate_z, scale, translate

__all__ = [
    "CONVENTIONS", "OUTPUTS", "AmbientLight", "AreaLight", "Camera", "DeviceInfo", "DirectionalLight", "Frame",
    "Material", "Mesh", "NoAdapterError", "Node", "PointLight", "Renderer", "Scene", "Shadow", "SpotLight", "Texture",
    "rotate", "rotate_x", "rotate_y", "rotate_z", "scale", "translate",
]
__version__ = "0.1.0"
