"""Between the two reflection models: the Phong parameters that stand in for a glTF
metallic-roughness material (docs/materials.md derives them)."""

from __future__ import annotations

import dataclasses
import math
import warnings

from .scene import Material, Shading

# Perceptual roughness below this renders as this (MIN_ROUGHNESS in wgsl/shared/pbr.wgsl).
MIN_ROUGHNESS = 0.045
DIELECTRIC_F0 = 0.04    # glTF's reflectance at normal incidence of non-metals


def phong_from_pbr(material: Material, shading: Shading = "phong") -> Material:
    """A copy of ``material`` for the course's illumination model (``shading``: flat, gouraud
    or phong) that looks like its PBR version under the same lights:
    ``kd = (1 - metallic) / pi`` and ``ka = 1 - metallic`` (the Lambert term of c_diff and the
    PBR ambient term, under wgraster's light units), ``specular = F0 = mix(0.04, color,
    metallic)``, ``shininess = (2 / alpha^2 - 2) / 4`` (the Blinn-Phong exponent of the GGX
    lobe's width, over four for a V.R lobe) and ``ks = 1 / (4 pi alpha^2)`` (the lobe's peak,
    F0 D Vis at normal incidence), with ``alpha = max(roughness, MIN_ROUGHNESS)^2``. Colour,
    emission, double-sidedness and every map but the metallic-roughness map are kept; that
    map has no Phong counterpart and is dropped with a warning (the factors alone are used)."""
    if not isinstance(material, Material):
        raise TypeError(f"phong_from_pbr takes a wgraster.Material, got {type(material).__name__}")
    if shading == "pbr":
        raise ValueError("phong_from_pbr gives a flat, gouraud or phong material, not 'pbr'")
    material.validate()
    if material.metallic_roughness_map is not None:
        warnings.warn("phong_from_pbr: the metallic_roughness_map has no Phong counterpart and is dropped "
                      "(the metallic and roughness factors are used)", stacklevel=2)
    m = material.metallic
    alpha = max(material.roughness, MIN_ROUGHNESS) ** 2
    f0 = tuple(DIELECTRIC_F0 + (c - DIELECTRIC_F0) * m for c in material.color)
    return dataclasses.replace(
        material, shading=shading, ka=1.0 - m, kd=(1.0 - m) / math.pi, ks=1.0 / (4.0 * math.pi * alpha * alpha),
        specular=f0, shininess=(2.0 / (alpha * alpha) - 2.0) / 4.0, metallic_roughness_map=None)
