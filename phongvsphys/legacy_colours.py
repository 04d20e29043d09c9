"""Mitsuba 0.x colour elements made Mitsuba 3's: moved to :mod:`phongvsphys.legacy.colours`
(re-exported here, where it used to be)."""

from .legacy.colours import _bad_colour, _check_numbers, _element_name, _fix_colours, _srgb_values  # noqa: F401
