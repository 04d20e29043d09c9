"""The standalone evaluator's former module: its parts now live in :mod:`phongvsphys.render`
(``factors``, ``shading``, ``environment``, ``conventions``, ``evaluator``). The names below
are kept here so that ``from phongvsphys.evaluator import shade, Factors`` keeps working."""

from .render.conventions import (OPENGL_DEFAULT_GLOBAL_AMBIENT, OPENGL_MAX_EXPONENT, ChainConvention,  # noqa: F401
                                 OpenGLConvention, convention)
from .render.environment import ALBEDO_TABLE_SIZE  # noqa: F401
from .render.evaluator import shade  # noqa: F401
from .render.factors import CONVENTIONS, PRESETS, FactorLanes, Factors  # noqa: F401

__all__ = ["shade", "CONVENTIONS", "Factors", "FactorLanes", "PRESETS"]
