"""Stage 9 of the import, the finish: every field the model's version has given its default,
the 1.2 tables checked against the meshes, the model converted to the version asked for, and
the bump textures of a file without the contract added where that version has a bump entry."""

from __future__ import annotations

from ...format.model import Sod, Texture
from ...format.versions import supported
from ..document import GltfImportError
from .state import GltfImport, ImportState
from .tables import mesh_tables


def read(st: ImportState) -> GltfImport:
    """The result of the import."""
    from ...semantics.versionconv import convert_version

    sod = st.sod
    assert sod is not None  # the tables stage made it
    bumps = [st.bumps.get(id(n.mesh)) if n.mesh is not None else None for n in sod.nodes]
    fill_by_version(sod)
    mesh_tables(st, sod)
    target = st.asked_version or st.source_version
    if target not in supported():
        raise GltfImportError(f"version {target!r} cannot be written ({', '.join(supported())})")
    if target != sod.version:
        sod, dropped = convert_version(sod, target, lossy=True)
        st.notes.extend(f"version {target}: dropped {d}" for d in dropped)
    for node, bump in zip(sod.nodes, bumps):
        if bump and node.mesh is not None and node.mesh.textures is not None and len(node.mesh.textures) == 1:
            node.mesh.textures.append(Texture(name=bump, flags=0x200))
            node.mesh.mesh_flags = (node.mesh.mesh_flags or 0) | 2
    return GltfImport(sod, st.notes, st.images, st.contract)


def fill_by_version(sod: Sod) -> None:
    """Give every field the model's version has and the extras left out its default, and
    clear the defaults of the fields it does not have: the record layer's fitting
    (:meth:`sodschema.format.records.Record.fit`), whose guards decide."""
    from ...format.schema import SOD

    SOD.fit(sod, sod.version)
