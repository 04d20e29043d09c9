"""Validation of the lights' and the material's values, and their entry into Dr.Jit kernels.

Each validator returns the normalised value or raises ``ValueError`` naming the argument and
the value. The ``opaque_*`` helpers make a Python value an opaque Dr.Jit constant (device
memory): a Python float used in a traced expression is baked into the kernel as a literal,
so a new light position or colour would compile a new kernel.
"""

from __future__ import annotations

import contextlib
import math

import drjit as dr
import mitsuba as mi
import numpy as np


def finite_float(value, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")  # a plain float, not NumPy's repr
    return number


def triple(value, name: str, what: str) -> tuple[float, float, float]:
    """Three finite floats from a 3-sequence, or a ``ValueError`` saying ``name`` must be ``what``."""
    try:
        components = tuple(value)
    except TypeError:
        raise ValueError(f"{name} must be {what}, got {value!r}") from None
    if len(components) != 3:
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return tuple(finite_float(c, name) for c in components)


def colour(value, name: str) -> tuple[float, float, float]:
    """A colour: a float or an RGB triple of finite values >= 0, as a 3-tuple."""
    if isinstance(value, (int, float, np.floating, np.integer)):
        value = (value, value, value)
    result = triple(value, name, "a number or an RGB triple")
    if any(c < 0.0 for c in result):
        raise ValueError(f"{name} must be >= 0 in every channel, got {value!r}")
    return result


def vector(value, name: str, nonzero: bool = False) -> tuple[float, float, float]:
    """A 3-vector of finite floats; ``nonzero`` rejects the zero vector (a direction)."""
    result = triple(value, name, "a 3-vector")
    if nonzero and math.sqrt(sum(c * c for c in result)) == 0.0:
        raise ValueError(f"{name} must not be the zero vector, got {result!r}")  # plain floats, not NumPy's reprs
    return result


def non_negative(value, name: str) -> float:
    number = finite_float(value, name)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return number


def count(value, name: str) -> int:
    """An integer >= 1 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def attenuation(value, name: str = "attenuation") -> tuple[float, float, float]:
    """OpenGL's (k_c, k_l, k_q): each >= 0 (glLight rejects negatives), not all zero."""
    result = tuple(non_negative(c, name) for c in triple(value, name, "a triple (c1, c2, c3)"))
    if not any(result):
        raise ValueError(f"{name} must not be all zero (1/(c1 + c2 d + c3 d^2) would divide by zero), got {value!r}")
    return result


def store(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)  # frozen dataclasses store validated values this way


def normalize(v) -> tuple[float, float, float]:
    length = math.sqrt(sum(c * c for c in v))
    return tuple(c / length for c in v)


def cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def light_colours(light, main: str = "intensity") -> None:
    """Validate the ambient and specular colours every light but the ambient one carries
    (``specular=None``: the light's ``main`` colour)."""
    store(light, "ambient", colour(light.ambient, "ambient"))
    specular = getattr(light, main) if light.specular is None else light.specular
    store(light, "specular", colour(specular, "specular"))


class _SharedConstants:
    """The opaque constants of one :func:`shared_constants` scope, by the order in which a
    call asks for them (and their type and value): the n-th constant of each call is one
    array, and two constants of one call are two, even of the same value (merging those
    would make the kernel's code depend on which values coincide)."""

    def __init__(self):
        self.arrays: dict = {}
        self.position = 0

    @contextlib.contextmanager
    def call(self):
        """One traced call (one combination of factors): its constants counted from the first."""
        self.position = 0
        yield


#: The open :func:`shared_constants` scope (``None``: none).
_SHARED: _SharedConstants | None = None


@contextlib.contextmanager
def shared_constants():
    """Within this scope, calls that ask for the same opaque constants in the same order
    (:meth:`_SharedConstants.call` around each) receive the same arrays.

    Two opaque constants of one value are two arrays to Dr.Jit, so the operations that read
    them are different operations; several :func:`~phongvsphys.render.evaluator.shade` calls
    traced into one kernel (one per combination of factors) then share nothing. In one scope
    they read the same arrays, and Dr.Jit's value numbering merges whatever no factor changes.
    Yields the scope; a scope inside another is the outer one.
    """
    global _SHARED
    outer = _SHARED
    _SHARED = _SharedConstants() if outer is None else outer
    try:
        yield _SHARED
    finally:
        _SHARED = outer


def opaque(kind, value):
    """``dr.opaque(kind, value)``, or the open :func:`shared_constants` scope's for this place
    in the call's sequence of constants."""
    if _SHARED is None:
        return dr.opaque(kind, value)
    key = (_SHARED.position, kind, value)
    _SHARED.position += 1
    if key not in _SHARED.arrays:
        _SHARED.arrays[key] = dr.opaque(kind, value)
    return _SHARED.arrays[key]


def shared_array(key, make):
    """``make()`` (a Dr.Jit array made from a table: a light's sample points), made once per
    ``key`` and place in the call in the open :func:`shared_constants` scope; always anew
    outside one."""
    if _SHARED is None:
        return make()
    full = (_SHARED.position, "array") + tuple(key)
    _SHARED.position += 1
    if full not in _SHARED.arrays:
        _SHARED.arrays[full] = make()
    return _SHARED.arrays[full]


def opaque_colour(rgb):
    return opaque(mi.Color3f, tuple(float(c) for c in rgb))


def opaque_scalar(value):
    return opaque(mi.Float, float(value))


def opaque_vector(xyz):
    return opaque(mi.Vector3f, tuple(float(c) for c in xyz))


def opaque_point(xyz):
    return opaque(mi.Point3f, tuple(float(c) for c in xyz))
