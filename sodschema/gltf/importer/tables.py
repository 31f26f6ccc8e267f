"""Stage 8 of the import, the tables: the node table in the file's order (the contract's, else
parents first, several top nodes under a new ``root``), the model, the mesh list of 1.0, the
file's other tables (legacy, animation references) and, in :func:`mesh_tables`, the texture and
lighting-material tables of 1.2 that go with the meshes."""

from __future__ import annotations

from typing import cast

import numpy as np

from ...base import words
from ...format.model import AnimationReference, LegacyEntry, Mesh, Node, NodeType, Sod
from ...format.meshtables import derived_tables, table_meshes, table_mismatches
from ...semantics.nodenames import NAME_LIMIT, unique_names
from ..contract import Key, rows_of
from ..document import fail
from .meshes import meshes_of
from .state import IDENTITY, ImportState, NodeOut
from .readers import LIMIT, extras_of, fresh, hint_number, hint_text, hint_u8


def read(st: ImportState) -> None:
    """The model: its nodes in order, its meshes (1.0), lighting materials, channels, tables."""
    outs = st.outs
    roots = [i for i, o in enumerate(outs) if o.node.parent == "" and (o.gltf is None or o.gltf not in st.parent_of)]
    order = node_order(st, outs)
    if order is None:
        order = pre_order_of(outs)
        if len(roots) > 1:
            st.notes.append(f"{len(roots)} top nodes: put under a new root node 'root'")
            root = NodeOut(None, Node(name="root"), children=list(roots))
            for i in roots:
                outs[i].node.parent = "root"
            outs.append(root)
            order = [len(outs) - 1] + order
    if len(order) > LIMIT:
        raise fail("nodes", f"{len(order)} nodes after splitting meshes: a SOD file holds at most {LIMIT}")
    if st.contract is None:
        unique_node_names(st, outs, order)
    listed = mesh_list(st, [outs[i] for i in order]) if st.oldest else None
    sod = Sod(version=st.source_version, nodes=[outs[i].node for i in order], meshes=listed)
    magic = st.hints.get(Key.MAGIC)
    if isinstance(magic, str) and magic in ("Storm3D_SW", "StarTrekDB"):
        sod.magic = magic
    sod.lighting_materials = st.lighting_materials
    sod.animation_channels = st.channels
    file_tables(st, sod)
    st.sod = sod


def unique_node_names(st: ImportState, outs: list[NodeOut], order: list[int]) -> None:
    """Every node of a file from another tool named as no other node is
    (:func:`~sodschema.semantics.nodenames.unique_names`, in file order: the first holder keeps a
    name), parent links and animation channels following; one note says how many were renamed.
    A SOD file links a node to its parent by name, and the game and the community's readers
    find nodes by name. A sprite's number goes after ``_``: the part before the first ``_``
    selects its sprite. A name ``extras.sod_name`` gives is a real file's and is kept, and a
    file with the contract keeps all its names: a real file's repeated sprite names come back
    as they were."""
    nodes = [outs[i].node for i in order]
    gltf = [outs[i].gltf for i in order]
    restored = [g is not None and extras_of(st.doc.item("nodes", g)).get(Key.NAME) == n.name
                for g, n in zip(gltf, nodes)]  # a real file's name, restored from the extras
    made = unique_names([n.name for n in nodes], kept=restored,
                        separators=["_" if n.node_type == NodeType.SPRITE else "." for n in nodes])
    renamed = [(n.name, new) for n, new in zip(nodes, made) if n.name != new]
    if not renamed:
        return
    for node, new in zip(nodes, made):
        node.name = new
    for out in outs:
        for c in out.children:
            outs[c].node.parent = out.node.name
    names = {o.gltf: o.node.name for o in outs if o.gltf is not None}
    for channel in st.channels:
        g = st.channel_nodes.get(id(channel))
        if g in names:
            channel.node = names[g]
    shown = ", ".join(f"{old!r} -> {new!r}" for old, new in renamed[:3])
    st.notes.append(f"{words.count(len(renamed), 'node')} renamed so that no two nodes share a name and none is "
                    f"over {NAME_LIMIT} bytes (a SOD file links parents by name): {shown}"
                    f"{', ...' if len(renamed) > 3 else ''}")


def node_order(st: ImportState, outs: list[NodeOut]) -> list[int] | None:
    """The contract's node order, when every node has a distinct ``sod_index``."""
    if st.contract is None:
        return None
    keys = [o.order for o in outs]
    if any(k is None for k in keys) or sorted(keys) != list(range(len(outs))):
        return None
    order = [0] * len(outs)
    for i, k in enumerate(keys):
        order[k] = i
    return order


def pre_order_of(outs: list[NodeOut]) -> list[int]:
    """The nodes parents first, siblings in order."""
    has_parent = {c for o in outs for c in o.children}
    order: list[int] = []
    stack = [i for i in reversed(range(len(outs))) if i not in has_parent]
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(outs[i].children))
    return order


def mesh_list(st: ImportState, outs: list[NodeOut]) -> list[Mesh]:
    """The oldest layout (1.0): the meshes in a list of their own, and every node naming the
    one it shows; ``outs`` are the nodes in file order, which this changes to that layout.

    The list is the contract's (:data:`Key.MESHES`), an entry taken while its glTF mesh
    still carries the entry's name (a mesh no node shows comes from a glTF mesh no node
    shows); then the meshes of nodes that no entry holds, named after their node. Nodes
    showing one glTF mesh name one mesh. A node showing no mesh keeps a stored name that
    names no mesh of the list. A node that shows a mesh takes the stored type the contract
    gives (:data:`Key.NODE_TYPE`), else 0, as the nodes of the one real file do.
    """
    r = st.doc
    shown: dict[int, Mesh] = {}  # glTF mesh -> its mesh as the first node showing it made it
    for o in outs:
        if o.gltf_mesh is not None and o.node.mesh is not None:
            shown.setdefault(o.gltf_mesh, o.node.mesh)
    listed: list[Mesh] = []
    held: set[int] = set()
    gltf_meshes = r.items("meshes")
    rows = rows_of(Key.MESHES, st.hints.get(Key.MESHES)) if st.contract is not None else None
    for k, (hinted_name, index) in enumerate(rows or []):
        name = hint_text(hinted_name or "")
        at = index if type(index) is int and 0 <= index < len(gltf_meshes) else None
        if name is not None and (at is None or (extras_of(gltf_meshes[at]).get(Key.NAME) or "") != name):
            holding = [i for i, gm in enumerate(gltf_meshes) if (extras_of(gm).get(Key.NAME) or "") == name]
            at = holding[0] if len(holding) == 1 else None  # a tool renumbered the meshes (Blender sorts them)
        if name is None or at is None:
            st.notes.append(f"mesh list entry {k} of the extras ({hinted_name!r}): no glTF mesh holds it "
                              "(it had no triangles, or was edited away): dropped")
            continue
        mesh: Mesh | None = shown.get(at)
        if mesh is None:  # a mesh no node shows
            made = meshes_of(st, at, name, IDENTITY)
            mesh = made[0] if made else None
        if mesh is None or id(mesh) in held:
            st.notes.append(f"mesh list entry {k} of the extras ({name!r}): its glTF mesh has no triangles, "
                              "or another entry holds it: dropped")
            continue
        mesh.name = name
        listed.append(mesh)
        held.add(id(mesh))
    names = {m.name for m in listed}
    for o in outs:
        node, mesh = o.node, o.node.mesh
        if mesh is not None:
            first = shown.get(o.gltf_mesh) if o.gltf_mesh is not None else None
            if first is not None and first is not mesh and id(first) in held:
                mesh.name = first.name
                if mesh == first:  # the same glTF mesh, made the same way: one mesh of the list
                    mesh = first
            if id(mesh) not in held:
                mesh.name = fresh(node.name, names)
                names.add(mesh.name)
                listed.append(mesh)
                held.add(id(mesh))
            node.mesh_name = mesh.name
        else:
            hinted = o.mesh_name_hint
            node.mesh_name = hinted if hinted and hinted not in names else ""
        if mesh is not None or o.role == "mesh":
            hinted_type = o.type_hint if o.type_hint not in (None, NodeType.EMITTER) else None
            node.node_type = hinted_type if hinted_type is not None else NodeType.NULL
        node.mesh = None
        exact = st.matrix16.get(o.gltf) if o.gltf is not None else None
        if exact is None:  # the MATRIX34 with a fourth column 0 0 0 1 (the assumed element order)
            exact = np.zeros((4, 4), "<f4")
            exact[:, :3], exact[3, 3] = np.asarray(node.local_transform, "<f4").reshape(4, 3), 1.0
        node.local_transform = exact
    return listed


def file_tables(st: ImportState, sod: Sod) -> None:
    hints = st.hints if st.contract is not None else {}
    legacy = rows_of(Key.LEGACY_TABLE, hints.get(Key.LEGACY_TABLE))
    if legacy is not None:
        entries = []
        for first, second, hexed in legacy:
            first, second = first or "", second or ""
            if hint_text(first) is not None and hint_text(second) is not None:
                try:
                    data = bytes.fromhex(hexed) if isinstance(hexed, str) else b""
                except ValueError:
                    data = b""
                if len(data) == 7:
                    entries.append(LegacyEntry(first=first, second=second, data=data))
        sod.legacy_table = entries
    refs = rows_of(Key.ANIMATION_REFERENCES, hints.get(Key.ANIMATION_REFERENCES))
    if refs is not None:
        out = []
        for kind, node, anim, offset in refs:
            node, anim = node or "", anim or ""
            if (hint_u8(kind) is not None and hint_text(node) is not None and hint_text(anim) is not None
                    and (offset is None or hint_number(offset) is not None)):
                out.append(AnimationReference(reference_type=cast(int, hint_u8(kind)), node=node, anim=anim,
                                              playback_offset=None if offset is None else np.float32(hint_number(offset))))
        sod.animation_references = out
    elif Key.ANIMATION_REFERENCES not in hints and st.contract is not None and Key.LIGHTING_MATERIALS in hints:
        sod.animation_references = None


def mesh_tables(st: ImportState, sod: Sod) -> None:
    """Where the tables go with the meshes (1.2): the contract's, while they still do; else
    the ones the meshes imply (:func:`~sodschema.format.meshtables.derived_tables`), with at most one
    material after the meshes' (a stored trailing one such as ``Default`` first): a
    material no mesh names any longer (a tool merged two) is dropped."""
    found = table_mismatches(sod)
    if not found:
        return
    sod.legacy_table, materials = derived_tables(sod)
    meshes = len(table_meshes(sod))
    dropped = [m.name for m in materials[meshes + 1:]]
    sod.lighting_materials = materials[:meshes + 1]
    st.notes.append(f"texture and lighting-material tables derived from the meshes ({len(found)} "
                      f"{'entry' if len(found) == 1 else 'entries'} no longer went with them)"
                      + (f"; lighting materials no mesh names dropped: {', '.join(map(repr, dropped))}"
                         if dropped else ""))
