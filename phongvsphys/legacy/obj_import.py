"""``phongvsphys import MODEL.obj -o DIR``: a Wavefront OBJ/MTL model as a Mitsuba 3 scene.

Writes ``DIR/scene.xml``, one PLY file per (object or group, material) pair under
``DIR/meshes/``, the textures under ``DIR/textures/`` and ``DIR/notes.txt`` (one line per
thing approximated or not read). Materials are ``phong`` BSDFs (:mod:`.obj_materials`).

- **Meshes** are written with ``mi.Mesh.write_ply``: it writes exactly what Mitsuba's ``ply``
  loader reads (binary, with the ``nx``/``u``/``v`` names it expects), needs nothing beyond
  Mitsuba, and the meshes are checked by loading them the same way. Each distinct
  (position, texcoord, normal) triple of a part is one vertex; a part where some corner lacks
  a normal (or texcoord) is written without them (Mitsuba then shades it flat); texture ``v``
  is flipped (``1 - v``), as Mitsuba's own ``obj`` loader does (OBJ's origin is bottom left).
- **Camera**: an OBJ has none. The default view is OpenGL's (from +z towards -z, y up);
  ``view`` picks another side. The bounding sphere of the model fills the smaller side of a
  40 degree field of view (``fov_axis="smaller"``), so every aspect of the film frames it all.
- **Light**: faces whose material emits (``Ke`` > 0, ``illum 0``) get an ``area`` emitter.
  With none, or with ``light`` given, one light of the lecture's kinds is put above the camera
  (:data:`LIGHTS`), with the irradiance ``pi`` at the model's centre (a white Lambertian
  surface facing it has radiance 1).

The scene XML is written by :func:`_write_scene` (ElementTree): Mitsuba 3.9's
``mitsuba.parser.write_string`` cannot write a node of a Python plugin (``phong``) it did
not read from a file.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserError
from .obj_materials import phong_material, xml_id
from .obj_mtl import read_obj
from .xml_text import xml_comment

#: The views: name -> (direction from the model's centre to the camera, up).
VIEWS = {"front": ((0, 0, 1), (0, 1, 0)), "back": ((0, 0, -1), (0, 1, 0)), "right": ((1, 0, 0), (0, 1, 0)),
         "left": ((-1, 0, 0), (0, 1, 0)), "top": ((0, 1, 0), (0, 0, -1)), "bottom": ((0, -1, 0), (0, 0, 1))}

#: The lights ``light`` may name (Mitsuba plugin names of the lecture's light types).
LIGHTS = ("point", "spot", "directional", "area", "constant")

#: The field of view, in degrees, on the film's smaller side.
FOV = 40.0

SCENE_VERSION = "3.0.0"


@dataclass
class ImportResult:
    """What :func:`import_obj` wrote: ``scene`` (the scene.xml path), ``parts`` (shape id ->
    (triangles, material id)), ``notes`` (one line each), ``cameras`` (each view's framing)."""

    scene: Path
    parts: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    cameras: dict = field(default_factory=dict)  # view -> (origin, target, up) of each view's framing
    material_ids: dict = field(default_factory=dict)  # MTL material name -> its XML id


def _part_mesh(model, part, path: Path, name: str) -> list[str]:
    """Write the faces of ``part`` (an :class:`~.obj_mtl.ObjPart` of ``model``) to the PLY ``path``.

    Returns notes (normals or texcoords present on only some corners)."""
    import mitsuba as mi

    corners = part.corners.reshape(-1, 3)
    notes, columns = [], [0]
    for column, what in ((1, "texture coordinates"), (2, "normals")):
        given = corners[:, column] >= 0
        if given.all():
            columns.append(column)
        elif given.any():
            notes.append(f"shape {name!r}: {int((~given).sum())} of {len(given)} corners have no {what}: "
                         f"written without them")
    keys, inverse = np.unique(corners[:, columns], axis=0, return_inverse=True)
    mesh = mi.Mesh(name, len(keys), len(part.corners), has_vertex_normals=2 in columns,
                   has_vertex_texcoords=1 in columns)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(model.positions[keys[:, 0]].astype(np.float32).ravel())
    params["faces"] = mi.UInt32(inverse.reshape(-1).astype(np.uint32))
    if 1 in columns:
        uv = model.texcoords[keys[:, columns.index(1)]].copy()
        uv[:, 1] = 1.0 - uv[:, 1]  # OBJ's v runs up from the bottom; Mitsuba's obj loader flips it too
        params["vertex_texcoords"] = mi.Float(uv.astype(np.float32).ravel())
    if 2 in columns:
        normals = model.normals[keys[:, columns.index(2)]]
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        if (length == 0).any():
            raise UserError(f"{model.path}: shape {name!r} uses a normal (vn) of length 0")
        params["vertex_normals"] = mi.Float((normals / length).astype(np.float32).ravel())
    params.update()
    mesh.write_ply(str(path))
    return notes


def _frame(positions: np.ndarray, view: str):
    """Camera origin, target, up, distance and radius framing ``positions`` from ``view``."""
    if view not in VIEWS:
        raise UserError(f"import: unknown view {view!r}; choose one of {', '.join(VIEWS)}")
    low, high = positions.min(axis=0), positions.max(axis=0)
    centre, radius = (low + high) / 2, float(np.linalg.norm(high - low)) / 2
    if radius == 0:
        raise UserError("import: the model's faces are all at one point: nothing to frame")
    direction, up = (np.asarray(v, dtype=np.float64) for v in VIEWS[view])
    distance = radius / math.sin(math.radians(FOV / 2))  # the bounding sphere touches the smaller side
    return centre + direction * distance, centre, up, distance, radius


#: Below this share of a view's pixels showing a face from its front, the import names a better view.
SEEN_FROM_FRONT_MIN = 0.01
#: What the note of :func:`view_note` says, for those who pass it on (the budget's "no object" error).
VIEW_NOTE_MARK = "sees a face from its front"


def front_shares(scene, cameras: dict, pixels: int = 32) -> dict:
    """Per view, the share of a ``pixels`` x ``pixels`` pinhole image (the import's field of
    view) whose first hit shows a face from its front (the shading normal's side): one-sided
    materials are black from behind, and a plane seen edge-on shows nothing, so near 0 the
    view sees no lit surface. Parameters: ``scene`` the loaded ``mi.Scene``; ``cameras`` view
    -> (origin, target, up), :attr:`ImportResult.cameras`."""
    import drjit as dr
    import mitsuba as mi

    steps = (np.arange(pixels) + 0.5) / pixels * 2.0 - 1.0
    x, y = (a.reshape(-1, 1) for a in np.meshgrid(steps, -steps))
    shares = {}
    for view, (origin, target, up) in cameras.items():
        forward = (target - origin) / np.linalg.norm(target - origin)
        right = np.cross(forward, up)
        right /= np.linalg.norm(right)
        directions = forward + math.tan(math.radians(FOV / 2)) * (x * right + y * np.cross(right, forward))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        ray = mi.Ray3f(mi.Point3f(*(np.full(len(directions), c, dtype=np.float32) for c in origin)),
                       mi.Vector3f(*(np.ascontiguousarray(directions[:, k], dtype=np.float32) for k in range(3))))
        si = scene.ray_intersect(ray)
        front = dr.select(si.is_valid() & (mi.Frame3f.cos_theta(si.wi) > 0.0), 1.0, 0.0)  # wi: the shading frame's
        shares[view] = float(np.asarray(front, dtype=np.float64).mean())
    return shares


def _add(parent: ET.Element, tag: str, name: str | None = None, value=None, **attributes) -> ET.Element:
    """A child ``<tag name=... value=...>`` of ``parent`` (a tuple value is written ``a, b, c``)."""
    element = ET.SubElement(parent, tag)
    if name is not None:
        element.set("name", name)
    if value is not None:
        element.set("value", ", ".join(f"{v:.9g}" for v in value) if isinstance(value, (tuple, list, np.ndarray))
                    else (f"{value:.9g}" if isinstance(value, float) else str(value)))
    for key, text in attributes.items():
        element.set(key, text)
    return element


def _add_value(parent: ET.Element, name: str, value: tuple) -> None:
    """A phong or emitter parameter (see :class:`~.obj_materials.PhongMaterial`) under ``parent``."""
    kind = value[0]
    if kind == "bitmap":
        texture = _add(parent, "texture", name, type="bitmap")
        _add(texture, "string", "filename", value[1])
        _add(texture, "boolean", "raw", "true" if value[2] else "false")
    else:
        _add(parent, kind, name, value[1])


def _light(scene: ET.Element, kind: str, origin, centre, up, radius: float) -> str:
    """Add the ``kind`` light above the camera at ``origin`` (irradiance pi at ``centre``); its note."""
    position = origin + up * radius
    distance = float(np.linalg.norm(position - centre))
    if kind == "constant":
        emitter = _add(scene, "emitter", type="constant", id="light")
        _add(emitter, "rgb", "radiance", (1.0, 1.0, 1.0))
        return "light: a constant environment of radiance 1 (irradiance pi on an unoccluded surface)"
    if kind == "area":
        # A square of side `radius` facing the centre; L A / d^2 = pi at the centre (small-source limit).
        shape = _add(scene, "shape", type="rectangle", id="light")
        transform = _add(shape, "transform", "to_world")
        _add(transform, "scale", value=radius / 2)
        _add(transform, "lookat", origin=", ".join(f"{v:.9g}" for v in position),
             target=", ".join(f"{v:.9g}" for v in centre), up=", ".join(f"{v:.9g}" for v in up))
        emitter = _add(shape, "emitter", type="area")
        radiance = math.pi * distance ** 2 / radius ** 2
        _add(emitter, "rgb", "radiance", (radiance,) * 3)
        return (f"light: an area light (a {radius:.4g} x {radius:.4g} square, radiance {radiance:.4g}) above the "
                f"camera, irradiance about pi at the model's centre")
    if kind == "directional":
        emitter = _add(scene, "emitter", type="directional", id="light")
        _add(emitter, "vector", "direction", tuple(centre - position))
        _add(emitter, "rgb", "irradiance", (math.pi,) * 3)
        return "light: a directional light from above the camera, irradiance pi"
    emitter = _add(scene, "emitter", type=kind, id="light")
    if kind == "spot":
        transform = _add(emitter, "transform", "to_world")
        _add(transform, "lookat", origin=", ".join(f"{v:.9g}" for v in position),
             target=", ".join(f"{v:.9g}" for v in centre), up=", ".join(f"{v:.9g}" for v in up))
        cutoff = min(89.0, 1.5 * math.degrees(math.atan2(radius, distance)))
        _add(emitter, "float", "cutoff_angle", cutoff)
    else:
        _add(emitter, "point", "position", tuple(position))
    _add(emitter, "rgb", "intensity", (math.pi * distance ** 2,) * 3)
    return (f"light: a {kind} light of intensity {math.pi * distance ** 2:.4g} W/sr above the camera "
            f"(irradiance pi at the model's centre)")


def _write_scene(path: Path, camera, size, spp: int, materials, shapes, lights: list, header: str) -> list[str]:
    """Write the scene XML ``path``: ``camera`` (origin, target, up, distance, radius), ``size``
    (width, height), ``spp``, ``materials`` (:class:`~.obj_materials.PhongMaterial`), ``shapes``
    (id, PLY name, material id, emission or None), ``lights`` (kinds to add); ``header`` a comment.
    Returns the lights' notes."""
    origin, target, up, distance, radius = camera
    scene = ET.Element("scene", version=SCENE_VERSION)
    integrator = _add(scene, "integrator", type="path")
    _add(integrator, "integer", "max_depth", 8)
    sensor = _add(scene, "sensor", type="perspective", id="camera")
    _add(sensor, "float", "fov", FOV)
    _add(sensor, "string", "fov_axis", "smaller")
    _add(sensor, "float", "near_clip", max(distance - radius, distance) * 1e-3)
    _add(sensor, "float", "far_clip", (distance + radius) * 10)
    transform = _add(sensor, "transform", "to_world")
    _add(transform, "lookat", origin=", ".join(f"{v:.9g}" for v in origin),
         target=", ".join(f"{v:.9g}" for v in target), up=", ".join(f"{v:.9g}" for v in up))
    sampler = _add(sensor, "sampler", type="independent")
    _add(sampler, "integer", "sample_count", spp)
    film = _add(sensor, "film", type="hdrfilm")
    _add(film, "integer", "width", size[0])
    _add(film, "integer", "height", size[1])
    _add(film, "rfilter", type="box")
    for material in materials:
        bsdf = _add(scene, "bsdf", type="phong", id=material.id)
        for name, value in material.params.items():
            _add_value(bsdf, name, value)
    for shape_id, mesh, material_id, emission in shapes:
        shape = _add(scene, "shape", type="ply", id=shape_id)
        _add(shape, "string", "filename", f"meshes/{mesh}")
        _add(shape, "ref", id=material_id)
        if emission is not None:
            _add_value(_add(shape, "emitter", type="area"), "radiance", emission)
    notes = [_light(scene, kind, origin, target, up, radius) for kind in lights]
    ET.indent(scene, "    ")
    path.write_text(xml_comment(header) + "\n" + ET.tostring(scene, encoding="unicode") + "\n", encoding="utf-8")
    return notes


def import_obj(obj: Path, out: Path, view: str = "front", lobe: str | None = None, light: str | None = None,
               size: tuple = (320, 240), spp: int = 64) -> ImportResult:
    """Import the OBJ file ``obj`` into the (existing, empty) folder ``out``; see the module docstring.

    Parameters: ``view`` a key of :data:`VIEWS`; ``lobe`` ``"blinn"`` (the MTL spec's, default)
    or ``"phong"``; ``light`` one of :data:`LIGHTS` (``None``: a point light only where no
    material emits); ``size`` the film's (width, height); ``spp`` samples per pixel.
    Raises :class:`UserError` (one line, naming the file and line) for bad input.
    """
    if lobe not in (None, "blinn", "phong"):
        raise UserError(f"import: unknown lobe {lobe!r}; choose blinn (the MTL spec's illum 2) or phong")
    if light is not None and light not in LIGHTS:
        raise UserError(f"import: unknown light {light!r}; choose one of {', '.join(LIGHTS)}")
    obj, out = Path(obj), Path(out)
    model = read_obj(obj)
    result = ImportResult(out / "scene.xml", notes=list(model.notes))
    used = np.unique(np.concatenate([p.corners[:, :, 0].ravel() for p in model.parts]))
    camera = _frame(model.positions[used], view)
    result.cameras = {other: _frame(model.positions[used], other)[:3] for other in VIEWS}
    (out / "meshes").mkdir(exist_ok=True)
    # Every XML id of the scene is unique: the camera's and light's, the materials', the shapes'.
    materials, shapes, taken = {}, [], {"camera", "light"}

    def unique(base: str) -> str:
        while base in taken:
            base += "_"
        taken.add(base)
        return base

    for part in model.parts:
        name = part.material or "default"
        if name not in materials:
            known = model.materials.get(part.material)
            if part.material is not None and known is None:
                result.notes.append(f"material {part.material!r} is in no material library: the default "
                                    f"(diffuse 0.8 grey)")
            elif part.material is None:
                result.notes.append("faces before any usemtl: the default material (diffuse 0.8 grey)")
            materials[name] = phong_material(known, name, lobe, out, unique(xml_id(name)))
            result.material_ids[name] = materials[name].id
            if materials[name].id != name:
                result.notes.append(f"material {name!r}: XML id {materials[name].id!r} (ids take letters, digits, "
                                    f"_ and -, and are unique in the scene)")
            result.notes += materials[name].notes
        material = materials[name]
        shape_id = unique(xml_id(f"{part.group}-{name}"))
        result.notes += _part_mesh(model, part, out / "meshes" / f"{shape_id}.ply", shape_id)
        shapes.append((shape_id, f"{shape_id}.ply", material.id, material.emission))
        result.parts[shape_id] = (len(part.corners), material.id)
    emits = any(s[3] is not None for s in shapes)
    lights = [light] if light else ([] if emits else ["point"])
    result.notes.append(f"camera: the {view} view ({'OpenGL' if view == 'front' else 'chosen'}: from "
                        f"{VIEWS[view][0]} towards the model, up {VIEWS[view][1]}), the bounding sphere filling a "
                        f"{FOV:g} degree field of view on the film's smaller side")
    result.notes.append(f"lobe: Ns read as the exponent of the {'Blinn (half-vector) lobe of the MTL spec' if lobe in (None, 'blinn') else 'mirror (phong) lobe, as --lobe asks'}")
    result.notes += _write_scene(result.scene, camera, size, spp, materials.values(), shapes, lights,
                                 f"Imported from {obj.name} by phongvsphys import: {len(shapes)} shapes, "
                                 f"{len(materials)} phong materials. The phong BSDF is phongvsphys's plugin: "
                                 f"call phongvsphys.set_variant() before mitsuba.load_file.")
    seen = view_note(result.scene, result.cameras, view)
    if seen:
        result.notes.append(seen)
    (out / "notes.txt").write_text("".join(f"{line}\n" for line in result.notes), encoding="utf-8")
    return result


def view_note(scene_path: Path, cameras: dict, view: str) -> str | None:
    """A note where the ``view`` camera sees (almost) no face from its front (:func:`front_shares`),
    naming the view that sees most (tinyobjloader's Cornell box from the front: the outside of
    its back wall; a floor plane at the camera's height: edge-on); ``None`` where it sees
    enough, or where the scene does not load (its caller says why)."""
    import mitsuba as mi

    try:
        scene = mi.load_file(str(scene_path))
    except Exception:  # the caller's own load reports it
        return None
    shares = front_shares(scene, {view: cameras[view]})
    if shares[view] >= SEEN_FROM_FRONT_MIN:
        return None
    shares.update(front_shares(scene, {other: c for other, c in cameras.items() if other != view}))
    best = max(shares, key=shares.get)
    return (f"camera: the {view} view {VIEW_NOTE_MARK} in {100 * shares[view]:.1f}% of its pixels (the rest "
            f"background, faces edge-on or from behind, where one-sided materials are black)"
            + (f"; the {best} view in {100 * shares[best]:.0f}% (phongvsphys import --view {best})"
               if shares[best] >= SEEN_FROM_FRONT_MIN else f"; no view sees {100 * SEEN_FROM_FRONT_MIN:g}% or more"))


#: Bump when what :func:`import_obj` writes changes: cached imports of older versions are not reused.
CACHE_VERSION = "3"  # 2: unique ids, clamped reflectances, map options skipped; 3: the view note


def _fingerprint(obj: Path) -> str:
    """A hash of what the import of ``obj`` reads: the OBJ's path and bytes, and the path, size
    and time of each MTL file and texture it names, with :data:`CACHE_VERSION`: an edit to any
    of them imports anew. (The OBJ is read once more here; a malformed one fails here, with
    the import's own message.)"""
    import hashlib

    model = read_obj(obj)
    digest = hashlib.sha256(CACHE_VERSION.encode())
    digest.update(str(obj.resolve()).encode("utf-8", "surrogateescape"))
    digest.update(obj.read_bytes())
    textures = [path for m in model.materials.values() for path, _ in m.maps.values()]
    for entry in sorted(set(model.libraries) | set(textures)):
        stat = entry.stat()
        digest.update(f"{entry}\0{stat.st_size}\0{stat.st_mtime_ns}\0".encode("utf-8", "surrogateescape"))
    return digest.hexdigest()[:24]


def imported_scene(obj) -> tuple[str, list[str]]:
    """The scene.xml of the OBJ file ``obj`` imported with the defaults of :func:`import_obj`, and
    its notes: for ``report``, ``render`` and ``sweep``, which take an ``.obj`` where a scene goes.

    The import is kept in the cache (:func:`phongvsphys.backend.cache_dir` ``obj/HASH``, see
    :func:`_fingerprint`), written into a temporary folder and renamed into place, so a run
    never sees half an import; without a cache folder it goes to a temporary folder removed
    at exit.
    """
    import atexit
    import os
    import shutil
    import tempfile

    from ..backend import cache_dir

    obj = Path(obj)
    base = cache_dir("obj")
    if base is None:
        base = Path(tempfile.mkdtemp(prefix="phongvsphys-obj-"))
        atexit.register(shutil.rmtree, base, True)
    folder = base / _fingerprint(obj)
    if not (folder / "scene.xml").is_file():
        base.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".import-", dir=base))
        try:
            import_obj(obj, staging)
            try:
                os.replace(staging, folder)
            except OSError:  # another run put the same import there first: use it
                if not (folder / "scene.xml").is_file():
                    raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    notes = (folder / "notes.txt").read_text(encoding="utf-8").splitlines()
    return str(folder / "scene.xml"), [f"imported from {obj.name}: {line}" for line in notes]
