"""A reader of Wavefront OBJ geometry and its MTL materials, with ``file:line`` errors.

What it reads (Wavefront Technologies, "Object Files (.obj)" and "Material Library File
(.mtl)", Advanced Visualizer manual, appendices B1 and B2):

- OBJ: ``v`` / ``vt`` / ``vn``, polygonal ``f`` (``v``, ``v/vt``, ``v//vn``, ``v/vt/vn``;
  negative indices count back from the last vertex read), ``g`` / ``o`` (the part a face
  belongs to), ``usemtl``, ``mtllib``, ``s`` (ignored: normals come from ``vn`` or the faces),
  ``\\`` line continuations. Lines, points and free-form geometry are skipped with a note.
- MTL: ``newmtl``, ``Ka`` / ``Kd`` / ``Ks`` / ``Ke`` (RGB; one number means grey), ``Ns``,
  ``Ni``, ``d``, ``Tr``, ``illum``, and the ``map_*`` textures (their options are skipped, the
  file name is the rest of the line, relative to the MTL's folder). Other statements (the PBR
  extension's ``Pr`` / ``Pm`` ..., ``bump``, ``refl``) are kept as notes.

A malformed statement is a :class:`~phongvsphys.errors.UserError` of one line naming the file
and the line number. The parsing walks the file's lines once; the faces are gathered into
NumPy arrays per (part, material) pair.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserError

#: The colour of a material the OBJ names but no MTL defines (and of faces before any ``usemtl``).
DEFAULT_KD = (0.8, 0.8, 0.8)

#: The MTL maps read into textures; others are named in the notes.
TEXTURE_MAPS = ("map_Kd", "map_Ks", "map_Ns", "map_Ka", "map_Ke")

#: MTL statements kept in the notes only (the PBR extension and what the phong plugin lacks).
NOTED_STATEMENTS = ("Pr", "Pm", "Ps", "Pc", "Pcr", "aniso", "anisor", "Tf", "sharpness", "map_d", "map_Pr",
                    "map_Pm", "map_Ps", "bump", "map_bump", "disp", "decal", "refl", "norm")

#: Texture options and how many arguments each takes at most (MTL spec, "Options for texture map statements").
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
                "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1,
                "-colorspace": 1}  # not the spec's: tinyobjloader reads it (colorspace-issue-184.mtl)
_WORD_OPTIONS = ("-blendu", "-blendv", "-cc", "-clamp", "-imfchan", "-type", "-colorspace")


@dataclass
class MtlMaterial:
    """One ``newmtl`` of an MTL file.

    Fields: ``name``; ``where`` (``file:line`` of its ``newmtl``); ``ka`` / ``kd`` / ``ks`` /
    ``ke`` (RGB tuples, ``None`` where the file does not give them); ``ns``, ``ni``, ``d``,
    ``tr`` (floats or ``None``); ``illum`` (int or ``None``); ``maps`` (statement, e.g.
    ``map_Kd`` -> the texture's absolute path); ``other`` (statements noted, not used).
    """

    name: str
    where: str
    ka: tuple | None = None
    kd: tuple | None = None
    ks: tuple | None = None
    ke: tuple | None = None
    ns: float | None = None
    ni: float | None = None
    d: float | None = None
    tr: float | None = None
    illum: int | None = None
    maps: dict = field(default_factory=dict)
    other: list = field(default_factory=list)


@dataclass
class ObjPart:
    """The faces of one (object or group, material) pair: ``corners`` an ``(n, 3, 3)`` int array of
    triangles x corners x (position, texcoord, normal) indices, 0-based, -1 where absent."""

    group: str
    material: str | None
    corners: np.ndarray


@dataclass
class ObjModel:
    """An OBJ file read: ``positions`` / ``texcoords`` / ``normals`` (float arrays), ``parts``
    (:class:`ObjPart`, in order of first use), ``materials`` (name -> :class:`MtlMaterial`,
    from every ``mtllib`` found), ``notes`` (one line per thing not read or approximated),
    ``libraries`` (the MTL files read)."""

    path: Path
    positions: np.ndarray
    texcoords: np.ndarray
    normals: np.ndarray
    parts: list
    materials: dict
    notes: list
    libraries: list = field(default_factory=list)


def _logical_lines(path: Path):
    """``(line number, text)`` of each statement of ``path``, continuations joined, comments cut.

    A file that cannot be read or decoded is a one-line error naming it."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")  # exporters write their locale's 8-bit names; numbers are ASCII
    pending, start = "", 0
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].rstrip()
        if line.endswith("\\"):
            pending, start = pending + line[:-1] + " ", start or number
            continue
        line, first = pending + line, start or number
        pending, start = "", 0
        if line.strip():
            yield first, line.strip()


def _numbers(words, where: str, what: str, low: int, high: int) -> list[float]:
    """``words`` as ``low`` .. ``high`` finite floats, or a one-line error at ``where``."""
    if not low <= len(words) <= high:
        count = str(low) if low == high else f"{low} to {high}"
        raise UserError(f"{where}: {what} takes {count} numbers, got {len(words)} ({' '.join(words) or 'none'})")
    try:
        values = [float(w) for w in words]
    except ValueError:
        raise UserError(f"{where}: {what}: {' '.join(words)!r} is not a list of numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise UserError(f"{where}: {what}: the numbers must be finite, got {' '.join(words)}")
    return values


def _colour(words, where: str, what: str) -> tuple:
    """An MTL colour statement's RGB (``r [g b]``; ``spectral`` and ``xyz`` forms are refused)."""
    if words and words[0] in ("spectral", "xyz"):
        raise UserError(f"{where}: {what} {words[0]} colours are not supported; give r g b")
    values = _numbers(words, where, what, 1, 3)
    if len(values) == 2:
        raise UserError(f"{where}: {what} takes 1 or 3 numbers (r g b), got 2")
    if any(v < 0 for v in values):
        raise UserError(f"{where}: {what} must not be negative, got {' '.join(words)}")
    return tuple(values * 3 if len(values) == 1 else values)


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _map_file(words, where: str, statement: str) -> tuple[str, list[str]]:
    """The file name of a ``map_*`` statement, what follows its options (:data:`_MAP_OPTIONS`),
    and those options as written."""
    position, options = 0, []
    while position < len(words) - 1 and words[position] in _MAP_OPTIONS:
        option, start = words[position], position
        position += 1
        if option in _WORD_OPTIONS:  # on / off, a channel, a name: one word
            position += 1
        else:
            taken = 0
            while taken < _MAP_OPTIONS[option] and position < len(words) - 1 and _is_number(words[position]):
                position, taken = position + 1, taken + 1
        options.append(" ".join(words[start:position]))
    name = " ".join(words[position:])
    if not name:
        raise UserError(f"{where}: {statement} names no texture file")
    return name, options


def read_mtl(path: Path) -> tuple[dict, list]:
    """The materials of the MTL file ``path``: (name -> :class:`MtlMaterial`, notes)."""
    materials, notes, current = {}, [], None
    for number, line in _logical_lines(path):
        where = f"{path}:{number}"
        keyword, *words = line.split()
        if keyword == "newmtl":
            if not words:
                raise UserError(f"{where}: newmtl names no material")
            if " ".join(words) in materials:
                notes.append(f"{where}: material {' '.join(words)!r} defined again: this definition replaces the "
                             f"one at {materials[' '.join(words)].where}")
            current = materials[" ".join(words)] = MtlMaterial(" ".join(words), where)
            continue
        if current is None:
            raise UserError(f"{where}: {keyword!r} before any newmtl")
        if keyword in ("Ka", "Kd", "Ks", "Ke"):
            setattr(current, keyword.lower(), _colour(words, where, keyword))
        elif keyword in ("Ns", "Ni", "d", "Tr"):
            value = _numbers(words[-1:] if keyword == "d" and words[:1] == ["-halo"] else words, where, keyword, 1, 1)[0]
            if keyword == "Ns" and value < 0:
                raise UserError(f"{where}: Ns must not be negative, got {value:g}")
            setattr(current, keyword.lower(), value)
        elif keyword == "illum":
            value = _numbers(words, where, "illum", 1, 1)[0]
            if value != int(value) or not 0 <= value <= 10:
                raise UserError(f"{where}: illum is an illumination model 0 to 10, got {' '.join(words)}")
            current.illum = int(value)
        elif keyword in TEXTURE_MAPS:
            name, options = _map_file(words, where, keyword)
            if options:
                notes.append(f"{where}: {keyword} option(s) {', '.join(options)} not applied (the texture is read "
                             f"as it is, mapped by the mesh's UVs)")
            texture = Path(name) if os.path.isabs(name) else path.parent / name
            if not texture.is_file():
                raise UserError(f"{where}: the {keyword} texture {name!r} is not a file ({texture})")
            current.maps[keyword] = (texture.resolve(), where)
        elif keyword in NOTED_STATEMENTS or keyword.startswith("map_"):
            current.other.append(f"{keyword} {' '.join(words)}".strip())
        else:
            notes.append(f"{where}: unknown MTL statement {keyword!r} skipped")
    return materials, notes


def _corner(token: str, counts, where: str) -> tuple:
    """The 0-based (position, texcoord, normal) indices of one face corner ``token``; -1 where absent."""
    fields = token.split("/")
    if len(fields) > 3 or not fields[0]:
        raise UserError(f"{where}: face corner {token!r} is not v, v/vt, v//vn or v/vt/vn")
    indices = []
    for text, count, what in zip(fields + [""] * (3 - len(fields)), counts, ("vertex", "texture vertex", "normal")):
        if not text:
            indices.append(-1)
            continue
        try:
            value = int(text)
        except ValueError:
            raise UserError(f"{where}: face corner {token!r}: {text!r} is not an index") from None
        resolved = value - 1 if value > 0 else count + value  # negative: back from the last one read
        if value == 0 or not 0 <= resolved < count:
            raise UserError(f"{where}: face corner {token!r}: {what} {value} does not exist "
                            f"({count} read so far)")
        indices.append(resolved)
    return tuple(indices)


def _find_library(name: str, obj: Path) -> Path | None:
    """The MTL file ``mtllib name`` means: as written, relative to the OBJ's folder, else the
    file of that name beside the OBJ (exporters write both relative and absolute paths)."""
    written = Path(name) if os.path.isabs(name) else obj.parent / name
    if written.is_file():
        return written
    beside = obj.parent / Path(name.replace("\\", "/")).name
    return beside if beside.is_file() else None


def read_obj(path: Path) -> ObjModel:
    """Read the OBJ file ``path`` and the MTL files it names; see the module docstring."""
    path = Path(path)
    data = {"v": [], "vt": [], "vn": []}
    parts: dict[tuple, list] = {}
    materials, notes, skipped, libraries = {}, [], {}, []
    group, obj_name, material = None, None, None
    for number, line in _logical_lines(path):
        where = f"{path}:{number}"
        keyword, *words = line.split()
        if keyword == "v":
            data["v"].append(_numbers(words, where, "v", 3, 4)[:3])  # a 4th (w) is a weight: ignored
        elif keyword == "vt":
            data["vt"].append((_numbers(words, where, "vt", 1, 3) + [0.0])[:2])
        elif keyword == "vn":
            data["vn"].append(_numbers(words, where, "vn", 3, 3))
        elif keyword == "f":
            if len(words) < 3:
                raise UserError(f"{where}: a face needs at least 3 corners, got {len(words)}")
            counts = (len(data["v"]), len(data["vt"]), len(data["vn"]))
            corners = [_corner(token, counts, where) for token in words]
            # A polygon becomes a fan of triangles around its first corner (convex polygons,
            # what exporters write; the MTL/OBJ spec requires planar convex faces).
            fan = [(corners[0], corners[i], corners[i + 1]) for i in range(1, len(corners) - 1)]
            parts.setdefault((group or obj_name or "default", material), []).extend(fan)
        elif keyword == "g":
            group = " ".join(words) or None
        elif keyword == "o":
            obj_name, group = " ".join(words) or None, None
        elif keyword == "usemtl":
            material = " ".join(words) or None
        elif keyword == "mtllib":
            if not words:
                raise UserError(f"{where}: mtllib names no file")
            for name in (words if all(w.lower().endswith(".mtl") for w in words) else [" ".join(words)]):
                library = _find_library(name, path)
                if library is None:
                    notes.append(f"{where}: the material library {name!r} is not a file (looked for "
                                 f"{path.parent / name} and beside the OBJ): its materials get the default")
                    continue
                found, more = read_mtl(library)
                libraries.append(library.resolve())
                materials.update(found)
                notes += more
        elif keyword in ("s", "mg", "lod", "usemap", "maplib", "shadow_obj", "trace_obj", "bevel", "c_interp",
                         "d_interp"):
            continue  # display and grouping attributes that change no geometry or material
        else:
            skipped[keyword] = skipped.get(keyword, 0) + 1
    for keyword, count in skipped.items():
        notes.append(f"{path}: {count} '{keyword}' statement(s) skipped (only polygonal faces are read)")
    if not parts:
        raise UserError(f"{path} holds no faces (f statements)")
    arrays = {key: np.asarray(values, dtype=np.float64).reshape(-1, 3 if key != "vt" else 2)
              for key, values in data.items()}
    return ObjModel(path=path, positions=arrays["v"], texcoords=arrays["vt"], normals=arrays["vn"],
                    parts=[ObjPart(g, m, np.asarray(f, dtype=np.int64).reshape(-1, 3, 3))
                           for (g, m), f in parts.items()],
                    materials=materials, notes=notes, libraries=libraries)
