"""phongvsphys: where, and by how much, the empirical Phong model diverges from physics.

Importing this package first makes sure that drjit will load a libLLVM that works
(see :mod:`phongvsphys.backend`); only then are drjit and mitsuba imported.

Data flow: ``scenes`` -> renderers (``evaluator``, Mitsuba with the ``phong`` plugin or
physically based BSDFs) -> ``metrics`` -> ``report``. The formulas live in :mod:`.model`.
"""

from __future__ import annotations

from .backend import configure_llvm as _configure_llvm

_configure_llvm()

from .backend import default_variant, llvm_status, set_variant  # noqa: E402

from .versions import PACKAGE_VERSION as __version__  # noqa: E402

__all__ = ["set_variant", "default_variant", "llvm_status", "__version__", "shade", "render_hack", "budget",
           "render_step", "Budget", "Factors", "Material", "AmbientLight", "DirectionalLight", "PointLight",
           "SpotLight", "AreaLight", "MeshAreaLight", "verify"]
_LIGHT_NAMES = ("Material", "AmbientLight", "DirectionalLight", "PointLight", "SpotLight", "AreaLight", "MeshAreaLight")


def __getattr__(name):
    """Lazy exports: ``shade``, ``render_hack``, ``budget``, ``render_step``, ``Budget``,
    ``Factors``, ``Material``, the light types and ``verify`` import drjit/mitsuba only when first used,
    so that importing the package stays cheap and safe."""
    if name == "shade":
        from .render.evaluator import shade
        return shade
    if name == "render_hack":
        from .render.lecture import render_hack
        return render_hack
    if name in ("budget", "render_step", "Budget"):
        from . import error_budget
        return getattr(error_budget, name)
    if name == "Factors":
        from .render.factors import Factors
        return Factors
    if name == "verify":  # the bench (a callable package: phongvsphys.verify(bsdf, quick=True))
        import importlib
        return importlib.import_module(".verify", __name__)  # not "from . import": that calls this again
    if name in _LIGHT_NAMES:
        from . import lights
        return getattr(lights, name)
    raise AttributeError(f"module 'phongvsphys' has no attribute {name!r}")
