"""``phongvsphys.verify``: the test bench of the ``phong`` plugin, for any Mitsuba BSDF.

    >>> import phongvsphys, mitsuba as mi
    >>> phongvsphys.set_variant("llvm_ad_rgb")
    >>> result = phongvsphys.verify({"type": "roughconductor", "alpha": 0.2}, quick=True)
    >>> result.passed, result.checks["chi2"].detail

:func:`verify` (:mod:`.bench`) runs seven checks, each its own module: chi-square of
``sample()`` against ``pdf()`` (:mod:`.chi2`), sample weight against ``eval()/pdf()``
(:mod:`.weights`), reciprocity (:mod:`.reciprocity`), the white furnace (:mod:`.energy`),
NaN/Inf/negative scan (:mod:`.finite`), AD against finite differences (:mod:`.gradient`),
components and flags (:mod:`.components`). :mod:`.page` writes the HTML page of
``phongvsphys verify -o DIR``; :mod:`.specs` parses the CLI's BSDF argument.

The package itself is callable, ``phongvsphys.verify(bsdf, quick=True)``, as the issue's API
asks, and ``from phongvsphys.verify import verify`` gives the same function.
"""

from __future__ import annotations

import sys
import types

from .bench import CHECK_NAMES, CHECKS, verify
from .common import Check, Sizes, Verification

__all__ = ["verify", "Verification", "Check", "Sizes", "CHECKS", "CHECK_NAMES"]


class _CallableModule(types.ModuleType):
    """This package, callable: ``phongvsphys.verify(...)`` is :func:`verify` (a module named
    like the function it holds would otherwise shadow it on the parent package)."""

    def __call__(self, *args, **kwargs):
        return verify(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
