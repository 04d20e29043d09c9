"""Strict JSON (RFC 8259: no NaN or Infinity): an undefined figure is written as ``null``
with the reason beside it, so that every ``report.json`` and sweep record parses anywhere.
"""

from __future__ import annotations

import json
import math



#: Key of the map that :func:`strict_json` adds beside undefined figures: figure -> why.
UNDEFINED = "undefined"


def _why_not_finite(value: float, reasons: dict, key) -> str:
    if math.isnan(value):
        return reasons.get(key, "undefined: not a number (0/0, nothing to measure)")
    return f"undefined: {'+' if value > 0 else '-'}infinite (overflow beyond the floating-point range)"


def strict_json(obj, reasons: dict | None = None):
    """``obj`` with every NaN / infinite float replaced by ``None``, plus a reason.

    Parameters: ``obj``: dicts, lists, tuples, numbers (NumPy scalars and arrays too),
    strings; ``reasons``: optional ``{key: text}`` saying why a figure of that key can be
    NaN (an infinity is always an overflow). Each dict holding an undefined figure gets a
    map ``"undefined": {key: reason}`` beside it; an undefined list element is ``None``.
    """
    reasons = reasons or {}
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        obj = obj.tolist()  # NumPy arrays and scalars
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        clean, undefined = {}, {}
        for key, value in obj.items():
            if hasattr(value, "tolist"):
                value = value.tolist()
            if isinstance(value, float) and not math.isfinite(value):
                undefined[str(key)] = _why_not_finite(value, reasons, key)
            clean[str(key)] = strict_json(value, reasons)
        if undefined:
            clean[UNDEFINED] = {**clean.get(UNDEFINED, {}), **undefined} if isinstance(clean.get(UNDEFINED), dict) \
                else undefined
        return clean
    if isinstance(obj, (list, tuple)):
        return [strict_json(v, reasons) for v in obj]
    raise TypeError(f"strict_json: cannot write a {type(obj).__name__} as JSON")


def dumps_strict(obj, reasons: dict | None = None) -> str:
    """:func:`strict_json` of ``obj`` (``reasons`` as there) as indented JSON text."""
    return json.dumps(strict_json(obj, reasons), indent=1, allow_nan=False)
