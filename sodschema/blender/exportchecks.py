"""What a SOD file cannot hold, refused before anything is written, naming the object: a name
latin-1 cannot write, a count or an index over the format's largest (:data:`~sodschema.format.schema.MAX_COUNT`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sodschema.base.errors import SodError
from sodschema.format.model import Sod
from sodschema.format.schema import MAX_COUNT
from sodschema.semantics.scene import diffuse_texture

__all__ = ["check", "latin1", "fits"]


def fits(faces: np.ndarray) -> bool:
    """Whether every index of ``faces`` is one a SOD face can hold (0 to :data:`MAX_COUNT`)."""
    return not len(faces) or (faces.min() >= 0 and faces.max() <= MAX_COUNT)


def check(sod: Sod, objects: list[Any]) -> None:
    """What a SOD file cannot hold, named by the object: a name latin-1 cannot write, a count
    or index over 65,535."""
    by_node = {id(n): o for n, o in zip(sod.nodes, objects)}
    if len(sod.nodes) > MAX_COUNT:
        raise SodError(f"the scene has {len(sod.nodes):,} objects to write; a SOD file holds at most {MAX_COUNT:,} nodes")
    for node in sod.nodes:
        o = by_node.get(id(node))
        label = f"object {o.name!r}" if o is not None else f"node {node.name!r}"
        for what, text in (("name", node.name), ("parent name", node.parent), ("emitter name", node.emitter or "")):
            latin1(text, f"{label}: its {what}")
        if not node.name:
            raise SodError(f"{label}: a node needs a name")
        mesh = node.mesh
        if mesh is None:
            continue
        for what, text in (("texture", diffuse_texture(mesh)), ("texture material", mesh.texture_material or "")):
            latin1(text, f"{label}: its {what}")
        for what, arr in (("vertices", mesh.vertices), ("texture coordinates", mesh.texcoords)):
            if len(arr) > MAX_COUNT:
                raise SodError(f"{label}: {len(arr):,} {what}; a SOD mesh holds at most {MAX_COUNT:,}")
        for g in mesh.vertex_lighting_groups or []:
            latin1(g.lighting_material, f"{label}: its material name")
            if len(g.faces) > MAX_COUNT:
                raise SodError(f"{label}: {len(g.faces):,} triangles of material {g.lighting_material!r}; "
                               f"a SOD group holds at most {MAX_COUNT:,}")
            if not fits(np.asarray(g.faces)):
                raise SodError(f"{label}: a face indexes past {MAX_COUNT:,}")
        if mesh.vertex_lighting_groups is not None and len(mesh.vertex_lighting_groups) > MAX_COUNT:
            raise SodError(f"{label}: {len(mesh.vertex_lighting_groups):,} materials; a SOD mesh holds at most {MAX_COUNT:,}")
    for m in sod.lighting_materials:
        latin1(m.name, f"material {m.name!r}: its name")
    if len(sod.lighting_materials) > MAX_COUNT:
        raise SodError(f"{len(sod.lighting_materials):,} materials; a SOD file holds at most {MAX_COUNT:,}")


def latin1(text: str, where: str) -> None:
    """A SodError where ``text`` (``where`` says whose) has a character latin-1 cannot write."""
    try:
        text.encode("latin-1")
    except UnicodeEncodeError as exc:
        bad = text[exc.start]
        raise SodError(f"{where} {text!r} has {bad!r} (U+{ord(bad):04X}), which a SOD name (one byte a character, "
                       "latin-1) cannot hold") from None
