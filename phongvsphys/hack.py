"""The lecture's renderer's former module: its parts now live in :mod:`phongvsphys.render`
(``lecture``: :func:`render_hack` and :class:`LectureRenderer`; ``gbuffer``; ``scene_inputs``;
``environment``). The names below are kept here so that existing imports keep working."""

from .render.environment import EnvironmentMap  # noqa: F401
from .render.factors import CONVENTIONS  # noqa: F401
from .render.gbuffer import GBuffer, gbuffer, make_visibility  # noqa: F401
from .render.lecture import HackRenderer, LectureRenderer, render_hack  # noqa: F401
from .render.scene_inputs import (AREA_SHAPE_CLASSES, SUPPORTED_EMITTERS, lights_from_scene,  # noqa: F401
                                  material_from_bsdf, materials_from_scene, textured_area_lights)
from .scene_io import load_scene  # noqa: F401

__all__ = ["render_hack", "HackRenderer", "LectureRenderer", "gbuffer", "GBuffer", "load_scene", "lights_from_scene",
           "materials_from_scene", "make_visibility", "CONVENTIONS", "SUPPORTED_EMITTERS"]
