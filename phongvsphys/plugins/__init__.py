"""Mitsuba plugins defined by phongvsphys, registered per variant by :func:`register_all`."""

from __future__ import annotations


def register_all() -> None:
    """Register every plugin of this package with the *active* Mitsuba variant."""
    import mitsuba as mi

    from .phong import make_phong_bsdf_class

    phong_cls = make_phong_bsdf_class()
    mi.register_bsdf("phong", lambda props: phong_cls(props))
