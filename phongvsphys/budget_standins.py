"""The stand-in of every material of a budget's scene, on the other side of the chain.

A ``phong`` material gets two physically based stand-ins, one per step of the chain's end:
``microfacet`` keeps its directional albedo at normal incidence (only the lobe's shape
changes: :func:`phongvsphys.standins.stand_in_for_bsdf`), ``fresnel`` is physically plausible
(:func:`phongvsphys.plausible.plausible_stand_in`: a dielectric coat or a Fresnel conductor),
and the reference. A physical material gets its Phong stand-in
(:func:`phongvsphys.standins.phong_stand_in`), and both physical steps render it as authored.
"""

from __future__ import annotations

import numpy as np

from .budget_records import MaterialStandIn


def _energy_note(phong) -> dict | None:
    """The plugin's energy rescale of a Phong material, if it rescales: ``k_d + k_s`` (the
    largest channel) and the factor."""
    scale = phong.energy_scale
    if scale >= 1.0:
        return None
    peak = float(np.max(np.add(phong.diffuse, phong.specular)))
    return {"kd_plus_ks": peak, "factor": float(scale)}


def _plausible(bsdf, chosen):
    """(fresnel stand-in dictionary, its note) of a loaded ``phong`` BSDF."""
    from . import plausible, standins
    from .bsdf_reading import phong_equivalent

    try:
        phong = phong_equivalent(bsdf)
    except ValueError:
        return chosen.bsdf, "textured: the fresnel step keeps the albedo-keeping stand-in"
    rendered = phong.rendered()
    ks = standins.normalised_specular(phong, np.asarray(rendered.specular, dtype=np.float64))
    made = plausible.plausible_stand_in(rendered.diffuse, ks, phong.exponent, phong.lobe)
    return made.bsdf, made.note


def stand_ins(source, authored_scene, requested: dict | None, albedo_samples: int = 4096):
    """The stand-in of each BSDF node: ``(to_phong, to_microfacet, to_fresnel, records)``.

    The first three map BSDF node indices to replacements for
    :meth:`phongvsphys.scene_io.SceneSource.load`; ``records`` lists every material of the
    scene (:class:`MaterialStandIn`), diffuse ones included. A ``phong`` material's reference
    (``fresnel``) is one given in ``requested`` (BSDF id -> dict), else a sibling node
    ``ID.physical`` of the scene, else the plausible stand-in; its ``microfacet`` stand-in is
    always the albedo-keeping one. A physical material's Phong stand-in: a sibling ``ID.phong``,
    else the analytic mapping (with its BRDF-space error); ``diffuse`` needs none. Parameters:
    ``source`` the parsed scene, ``authored_scene`` it loaded, ``albedo_samples`` per angle of
    the albedo table of each Phong material.
    """
    from . import plausible, standins
    from .bsdf_reading import phong_equivalent
    from .scene_io import PHONG_PLUGINS, node_index

    by_id = {}
    for shape in authored_scene.shapes():
        by_id.setdefault(shape.bsdf().id(), shape.bsdf())
    to_phong, to_microfacet, to_fresnel, records = {}, {}, {}, []
    requested = dict(requested or {})
    for node in source.bsdfs:
        bsdf = by_id.get(node.id)
        is_phong = node.plugin in PHONG_PLUGINS
        record = MaterialStandIn(node.id, node.shapes, "physical" if is_phong else "phong", node.plugin, None, "")
        sibling = node_index(source, f"{node.id}.{record.side}")
        if is_phong:
            chosen = standins.stand_in_for_bsdf(bsdf)
            to_microfacet[node.index] = record.stand_in = chosen.bsdf
            record.source = f"albedo kept ({chosen.kind}): {chosen.note}"
            record.residual = {"albedo": {k: [float(x) for x in v] for k, v in chosen.albedo_residual.items()}}
            if node.id in requested:
                to_fresnel[node.index] = record.fresnel = requested.pop(node.id)
                record.fresnel_source = "given (--stand-in)"
            elif sibling is not None:
                to_fresnel[node.index] = sibling
                record.fresnel, record.fresnel_source = f"scene:{node.id}.physical", "named by the scene"
            else:
                to_fresnel[node.index], record.fresnel_source = _plausible(bsdf, chosen)
                record.fresnel = to_fresnel[node.index]
            try:
                phong = phong_equivalent(bsdf)
                record.energy = _energy_note(phong)
                named = {"phong": phong.as_dict(), "microfacet": chosen.bsdf}
                if isinstance(record.fresnel, dict):
                    named["fresnel"] = record.fresnel
                record.albedo = plausible.directional_albedos(named, samples=albedo_samples)
            except ValueError:
                pass  # textured: no single albedo to tabulate
        elif sibling is not None:
            to_phong[node.index] = sibling
            record.stand_in, record.source = f"scene:{node.id}.phong", "named by the scene"
        elif node.plugin == "diffuse":
            record.stand_in, record.source = None, "none needed: Lambert is the Phong model with k_s = 0"
        else:
            try:
                chosen = standins.phong_stand_in(bsdf)
            except ValueError as exc:
                raise ValueError(f"{source.label}: {exc}") from None
            to_phong[node.index] = record.stand_in = chosen.equivalent.as_dict()
            record.source = "analytic mapping (standins.phong_stand_in)"
            record.residual = {"ngan_error": chosen.error, "relative_error": chosen.relative_error}
        records.append(record)
    if requested:
        raise ValueError(f"--stand-in names BSDF(s) {sorted(requested)} that no phong material of "
                         f"{source.label} uses")
    return to_phong, to_microfacet, to_fresnel, records
