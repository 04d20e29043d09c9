"""Lights and materials of the lecture's lighting model, as plain validated value types.

These are frozen dataclasses holding Python floats only (no Dr.Jit arrays), so they can be
built, compared, printed and hashed anywhere; each light also answers, for Dr.Jit arrays of
shading points, where it is seen from them and with which factors (:mod:`.base`), which
:func:`phongvsphys.render.evaluator.shade` asks when it shades. Conventions, stated once:

- A *colour* is a float (grey) or an RGB triple; it is stored as a 3-tuple of floats.
- A *vector* is a 3-tuple of floats. Directions need not be unit length (they are
  normalised where they are used) but must not be zero.
- Every light may carry separate ``ambient`` and ``specular`` colours, as OpenGL keeps three
  colours per light (OpenGL 2.1 spec, section 2.14.1, Table 2.11): ``specular=None`` means
  the specular colour equals ``intensity``, and ``ambient`` defaults to 0 (glLight's default).
- Invalid values (negative colours or shininess, a zero-length direction, a spot cutoff
  outside 0..90 and not 180, NaN or infinity) raise ``ValueError`` naming the argument and
  the value.

The modules: :mod:`.values` (validation), :mod:`.base` (what every light shares),
:mod:`.delta` (ambient, directional, point, spot), :mod:`.area` (rectangles and disks),
:mod:`.mesh` (triangle meshes), :mod:`.material` (the material).
"""

from __future__ import annotations

from ..model import LOBES  # noqa: F401  (re-exported: the lobes are defined once, beside their formulas)
from .area import AREA_SHAPES, AreaLight, SurfaceLight
from .base import Incidence, Light
from .delta import AmbientLight, DirectionalLight, PointLight, SpotLight
from .material import Material
from .mesh import MeshAreaLight

__all__ = ["AmbientLight", "DirectionalLight", "PointLight", "SpotLight", "AreaLight", "MeshAreaLight", "Material",
           "Light", "SurfaceLight", "Incidence", "LIGHT_TYPES", "AREA_SHAPES", "LOBES"]

LIGHT_TYPES = (AmbientLight, DirectionalLight, PointLight, SpotLight, AreaLight, MeshAreaLight)
