"""The bench: :func:`verify` runs every check on one BSDF and returns a :class:`Verification`.

The checks, in order (one class each, one module each): ``chi2`` (:mod:`.chi2`),
``sample_weight`` (:mod:`.weights`), ``reciprocity`` (:mod:`.reciprocity`), ``energy``
(:mod:`.energy`), ``finite`` (:mod:`.finite`), ``gradient`` (:mod:`.gradient`),
``components`` (:mod:`.components`). They are the tests the project's ``phong`` plugin is
held to (tests/test_phong_bsdf.py), for any BSDF: a built-in, the ``phong`` plugin, a
user's own Python ``mi.BSDF`` subclass registered with ``mi.register_bsdf``.
"""

from __future__ import annotations

import time

from ..errors import UserError, exception_line, interrupt_in
from .chi2 import Chi2Check
from .common import Check, Sizes, Subject, Verification
from .components import ComponentsCheck
from .energy import EnergyCheck
from .finite import FiniteCheck
from .gradient import GradientCheck
from .reciprocity import ReciprocityCheck
from .weights import SampleWeightCheck

#: The checks of the bench, in the order they run and are shown.
CHECKS = (Chi2Check(), SampleWeightCheck(), ReciprocityCheck(), EnergyCheck(), FiniteCheck(), GradientCheck(),
          ComponentsCheck())
CHECK_NAMES = tuple(c.name for c in CHECKS)


def load_subject(bsdf, label: str | None = None):
    """The ``mi.BSDF`` for ``bsdf`` (an ``mi.BSDF``, a ``mi.load_dict`` dictionary or a spec
    string of :func:`phongvsphys.verify.specs.parse_spec`) and a label for it."""
    import mitsuba as mi

    if isinstance(bsdf, str):
        from .specs import parse_spec
        spec = parse_spec(bsdf)
        from .specs import load_spec
        return load_spec(spec), label or spec.label
    if isinstance(bsdf, dict):
        try:
            loaded = mi.load_dict(dict(bsdf))
        except Exception as exc:  # Mitsuba's own error: one line that names the problem
            raise UserError(f"verify: Mitsuba could not load {bsdf!r}: {exception_line(exc)}") from None
        if not isinstance(loaded, mi.BSDF):
            raise UserError(f"verify: {bsdf!r} loads a {type(loaded).__name__}, not a BSDF")
        return loaded, label or str(bsdf.get("type", "bsdf"))
    if isinstance(bsdf, mi.BSDF):
        return bsdf, label or bsdf.class_name()
    raise UserError(f"verify: expected a mi.BSDF, a load_dict dictionary or a BSDF spec, got {type(bsdf).__name__}")


def verify(bsdf, *, quick: bool = False, sizes: Sizes | None = None, label: str | None = None, seed: int = 0,
           checks=None, progress=None) -> Verification:
    """Run the bench on ``bsdf`` and return a :class:`Verification` (``.passed``, ``.checks``).

    Parameters: ``bsdf`` a loaded ``mi.BSDF``, a ``mi.load_dict`` dictionary or a spec string
    (``TYPE:KEY=VALUE,...`` or ``PATH.xml#ID``); ``quick`` small sizes (:meth:`Sizes.quick`,
    seconds); ``sizes`` explicit sizes (overrides ``quick``); ``label`` its name in tables;
    ``seed`` of every random query; ``checks`` names of the checks to run (default: all of
    :data:`CHECK_NAMES`); ``progress`` called with each check's name before it runs.

    Runs in the active Mitsuba variant, which must be a JIT RGB one (``llvm_ad_rgb``,
    ``cuda_ad_rgb``; the default tool variant is activated when none is). A check that raises
    (a user's BSDF may) fails with the exception's line as its detail; the others still run.
    The BSDF's parameters are varied by some checks (``finite``, ``gradient``) and restored.
    """
    from ..backend import require_tool_variant

    require_tool_variant("phongvsphys.verify")
    loaded, name = load_subject(bsdf, label)
    wanted = CHECK_NAMES if checks is None else tuple(checks)
    unknown = [c for c in wanted if c not in CHECK_NAMES]
    if unknown:
        raise UserError(f"verify: unknown check(s) {', '.join(map(repr, unknown))} (known: {', '.join(CHECK_NAMES)})")
    chosen = sizes or (Sizes.quick() if quick else Sizes())
    subject = Subject(loaded, name, int(seed))
    started = time.perf_counter()
    results: dict[str, Check] = {}
    # Checks that vary the parameters (and restore them) run last: a BSDF whose state an
    # update changes (principled adds components) is first seen as it was loaded.
    for check in sorted(CHECKS, key=lambda c: getattr(c, "varies_parameters", False)):
        if check.name not in wanted:
            continue
        if progress is not None:
            progress(check.name)
        t0 = time.perf_counter()
        try:
            result = check.run(subject, chosen)
        except Exception as exc:
            if interrupt_in(exc) is not None:
                raise interrupt_in(exc) from None
            result = Check(check.name, False, None, None, f"raised {type(exc).__name__}: {exception_line(exc)}")
        result.seconds = time.perf_counter() - t0
        results[check.name] = result
    results = {c.name: results[c.name] for c in CHECKS if c.name in results}  # the order of CHECKS
    verification = Verification(name, results, time.perf_counter() - started)
    verification.analysis = _lobe(loaded, chosen)
    return verification


def _lobe(bsdf, sizes: Sizes):
    """The in-plane lobes of ``bsdf`` for the page (``None`` if it cannot be evaluated)."""
    from .. import analysis

    try:
        return analysis.in_plane_lobe(bsdf, analysis.LOBE_INCIDENCE_DEG, sizes.lobe_angles)
    except Exception:  # a broken BSDF: the checks above have said why
        return None
