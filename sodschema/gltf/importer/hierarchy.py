"""Stage 2 of the import, the hierarchy: the parent links of the glTF nodes (checked: one
parent each, no cycle), the scenes' top nodes, the extras contract the file carries, the walk
(parents first) and one :class:`~.state.NodeOut` per node imported, with its name, role and
parent (its transform and mesh come in the next stages)."""

from __future__ import annotations

from typing import Any

from ...format.model import Node, NodeType
from ...format.schema import MESH
from ...format.tree import cycles
from ...format.versions import REFERENCE_VERSION, supported
from ..contract import CONTRACT_VERSION, ROLE_TYPES, Key
from ..document import fail
from .names import node_name
from .state import ImportState, NodeOut
from .readers import LIMIT, extras_of, hint_text, hint_u16, sod_name, undo_suffix


def read(st: ImportState) -> None:
    """Fill the hierarchy fields of ``st`` and make its nodes."""
    link(st)
    st.tops = scene_tops(st)
    read_contract(st)
    st.walk = preorder(st, st.tops)
    if len(st.walk) > LIMIT:
        raise fail("nodes", f"{len(st.walk)} nodes in the scenes: a SOD file holds at most {LIMIT}")
    for g in st.walk:
        if g not in st.folded:
            make_node(st, g)


def link(st: ImportState) -> None:
    """``parent_of`` and ``children_of`` of every glTF node; an error where a node has two
    parents or the links form a cycle."""
    r = st.doc
    nodes = r.items("nodes")
    if len(nodes) > 16 * LIMIT:
        raise fail("nodes", f"{len(nodes)} nodes: a SOD file holds at most {LIMIT}")
    for i in range(len(nodes)):
        node = r.item("nodes", i)
        kids = r.get(node, "children", list, f"nodes[{i}].children", [])
        out = []
        for k, c in enumerate(kids):
            if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < len(nodes):
                raise fail(f"nodes[{i}].children[{k}]", f"{c!r} is not a node index")
            if c in st.parent_of or c == i:
                raise fail(f"nodes[{i}].children[{k}]", f"node {c} already has a parent (or is its own)")
            st.parent_of[c] = i
            out.append(c)
        st.children_of[i] = out
    for at in cycles(st.parent_of.get, len(nodes)):  # each node has one parent at most (above)
        raise fail(f"nodes[{at}]", "the node hierarchy has a cycle through this node")


def read_contract(st: ImportState) -> None:
    """The extras contract: on a top node (which Blender keeps), else in ``asset.extras``."""
    r = st.doc
    st.contract_node = next((t for t in st.tops if Key.CONTRACT in extras_of(r.item("nodes", t))), None)
    file_hints = extras_of(r.item("nodes", st.contract_node)) if st.contract_node is not None else {}
    asset_hints = extras_of(r.get(r.json, "asset", dict, "asset"))
    hints = file_hints or (asset_hints if Key.CONTRACT in asset_hints or Key.VERSION in asset_hints else {})
    contract = hints.get(Key.CONTRACT, 0 if hints else None)  # 0: the export's keys before the contract
    st.contract = contract if isinstance(contract, int) and not isinstance(contract, bool) else None
    if st.contract is not None and st.contract > CONTRACT_VERSION:
        st.notes.append(f"the file's extras contract {st.contract} is newer than {CONTRACT_VERSION}: "
                        "read as far as known")
    st.hints = hints
    source_version = hints.get(Key.VERSION)
    st.source_version = source_version if source_version in supported() else REFERENCE_VERSION
    st.oldest = MESH.has_in("name", st.source_version)
    st.polygon_layout = MESH.has_in("polygons", st.source_version)
    listed = hints.get(Key.LIGHTING_MATERIALS)
    st.listed_lighting = {e["name"] for e in listed if isinstance(e, dict) and isinstance(e.get("name"), str)} \
        if isinstance(listed, list) else set()


def scene_tops(st: ImportState) -> list[int]:
    r = st.doc
    scenes = r.items("scenes")
    r.index(r.json, "scene", "scenes", "scene", None)  # the default scene, if named, exists
    tops: list[int] = []
    seen: set[int] = set()
    views = {s for s in range(len(scenes)) if Key.VIEW in extras_of(r.item("scenes", s))}
    for s in range(len(scenes)):
        if s in views and len(views) < len(scenes):  # copies of nodes another scene holds
            continue
        scene = r.item("scenes", s)
        listed = r.get(scene, "nodes", list, f"scenes[{s}].nodes", [])
        for k, n in enumerate(listed):
            if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n < len(r.items("nodes")):
                raise fail(f"scenes[{s}].nodes[{k}]", f"{n!r} is not a node index")
            if n in st.parent_of:
                raise fail(f"scenes[{s}].nodes[{k}]", f"node {n} is a child, not a scene's top node")
            if n not in seen:
                seen.add(n)
                tops.append(n)
    if not scenes:
        tops = [i for i in range(len(r.items("nodes"))) if i not in st.parent_of]
    return tops


def preorder(st: ImportState, tops: list[int]) -> list[int]:
    walk: list[int] = []
    stack = list(reversed(tops))
    while stack:
        g = stack.pop()
        if Key.VIEW_OF in extras_of(st.doc.item("nodes", g)):  # a view's copy, in one scene after Blender
            continue
        walk.append(g)
        stack.extend(reversed(st.children_of.get(g, [])))
    return walk


def make_node(st: ImportState, g: int) -> None:
    """The SOD node of glTF node ``g``: its name, role (``extras.sod_type``, else the game's
    ``s_``/``e_`` prefixes, else mesh or null) and parent, appended to ``st.outs``."""
    r = st.doc
    gn = r.item("nodes", g)
    where = f"nodes[{g}]"
    extras = extras_of(gn)
    raw_name = r.get(gn, "name", str, where + ".name", None)
    if raw_name is None or (st.contract is None and not raw_name):
        raw_name = node_name(st, g)
    name = undo_suffix(raw_name, extras.get(Key.NAME))
    role = extras.get(Key.TYPE)
    emitter = hint_text(extras.get(Key.EMITTER))
    has_mesh = "mesh" in gn
    if isinstance(role, str) and role in ROLE_TYPES:
        kind: Any = ROLE_TYPES[role]
    elif isinstance(role, str) and role.startswith("type ") and role[5:].isdigit() and int(role[5:]) <= LIMIT:
        kind = int(role[5:])
    elif raw_name.startswith("s_") and len(raw_name) > 2 and not has_mesh:
        kind, name = NodeType.SPRITE, name[2:]
    elif raw_name.startswith("e_") and len(raw_name) > 2 and not has_mesh:
        kind, name = NodeType.EMITTER, name[2:]
        emitter = emitter or name.split("_")[0] or name
    else:
        kind = NodeType.MESH if has_mesh else NodeType.NULL
    mesh_at = g
    if kind == NodeType.MESH and not has_mesh and st.contract is not None:
        mesh_at = fold_mesh_child(st, g)
        has_mesh = mesh_at != g
    if kind == NodeType.MESH and not has_mesh:
        if not (st.oldest and hint_text(extras.get(Key.MESH_NAME))):  # there, a name of no mesh
            st.notes.append(f"{where} {raw_name!r}: a mesh node without a mesh: made a null node")
        kind = NodeType.NULL
    name = sod_name(name, where + ".name", st.notes)
    if kind == NodeType.EMITTER and not emitter:
        emitter = name.split("_")[0] or name
    if "skin" in gn and not (has_mesh and kind == NodeType.MESH):
        st.notes.append(f"{where} {raw_name!r}: skin dropped (it deforms no mesh here; SOD has no skinning)")
    parent_g = st.parent_of.get(g)
    parent_out = st.outs[st.index_of[parent_g]] if parent_g is not None else None
    parent_name = parent_out.node.name if parent_out is not None else ""
    if parent_out is None and st.contract is not None:
        stored = hint_text(extras.get(Key.PARENT))
        if stored:
            parent_name = stored
    out = NodeOut(g, Node(node_type=kind, name=name, parent=parent_name,
                          emitter=emitter if kind == NodeType.EMITTER else None), raw_name=raw_name)
    out.order = hint_u16(extras.get(Key.INDEX))
    if st.contract is not None:
        out.role, out.type_hint, out.mesh_name_hint = role, hint_u16(extras.get(Key.NODE_TYPE)), hint_text(
            extras.get(Key.MESH_NAME))
    if has_mesh and kind == NodeType.MESH:
        out.mesh_at = mesh_at
    elif has_mesh:
        st.notes.append(f"{where} {raw_name!r}: a {role} node's mesh is not imported")
    st.index_of[g] = len(st.outs)
    st.outs.append(out)
    if parent_out is not None:
        parent_out.children.append(len(st.outs) - 1)


def fold_mesh_child(st: ImportState, g: int) -> int:
    """The child holding a mesh node's mesh, where a tool moved it there (glTF-Transform's
    quantize gives such a node an unnamed child with the mesh and the dequantisation);
    its transform goes into the vertices (:func:`~.transforms.read`). ``g`` itself when there
    is none."""
    r = st.doc
    found = [c for c in st.children_of.get(g, [])
             if not r.item("nodes", c).get("name") and not extras_of(r.item("nodes", c))
             and "mesh" in r.item("nodes", c) and not st.children_of.get(c)]
    if len(found) != 1:
        return g
    c = found[0]
    st.folded.add(c)
    st.notes.append(f"nodes[{g}]: the mesh of its unnamed child nodes[{c}] taken, with the child's transform")
    return c
