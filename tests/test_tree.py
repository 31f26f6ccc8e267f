"""The tree view of the node list: always built, always terminates, never keyed by name."""

from __future__ import annotations

import sodschema
from sodschema import Node, NodeType, node_tree


def names(roots):
    return [(depth, t.name) for root in roots for depth, t in root.walk()]


def test_preorder_file_gives_its_own_order_back():
    nodes = [Node(name="root"), Node(name="a", parent="root"), Node(name="a1", parent="a"), Node(name="b", parent="root")]
    roots = node_tree(nodes)
    assert len(roots) == 1
    assert names(roots) == [(0, "root"), (1, "a"), (2, "a1"), (1, "b")]
    assert [t.index for _, t in roots[0].walk()] == [0, 1, 2, 3]
    assert roots[0].children[0].parent is roots[0]


def test_repeated_sprite_names_are_all_kept():
    nodes = [Node(name="root")] + [Node(node_type=NodeType.SPRITE, name="light", parent="root") for _ in range(24)]
    roots = node_tree(nodes)
    assert len(roots[0].children) == 24


def test_several_roots_missing_parents_and_child_before_parent():
    nodes = [
        Node(name="child", parent="late"),
        Node(name="root"),
        Node(name="late", parent="root"),
        Node(name="lost", parent="nowhere"),
        Node(name="second_root"),
    ]
    roots = node_tree(nodes)
    assert [r.name for r in roots] == ["root", "lost", "second_root"]
    assert names([roots[0]]) == [(0, "root"), (1, "late"), (2, "child")]
    assert roots[1].orphan and not roots[0].orphan
    sod = sodschema.Sod(nodes=nodes)
    assert sodschema.parse(sodschema.build(sod)).nodes == nodes  # order on disk kept


def test_cycles_are_cut_and_self_parents_are_roots():
    nodes = [Node(name="a", parent="b"), Node(name="b", parent="a"), Node(name="s", parent="s")]
    roots = node_tree(nodes)
    assert sum(len(list(r.walk())) for r in roots) == 3
    assert any(r.cycle for r in roots)


def test_deep_chains_do_not_recurse():
    nodes = [Node(name="n0")] + [Node(name=f"n{i}", parent=f"n{i - 1}") for i in range(1, 60_000)]
    roots = node_tree(nodes)
    depths = [d for d, _ in roots[0].walk()]
    assert depths[-1] == 59_999


def test_sod_tree_uses_the_nodes():
    sod = sodschema.Sod(nodes=[Node(name="root"), Node(name="x", parent="root")])
    assert [t.name for t in sod.tree()[0].children] == ["x"]


def test_the_tree_imports_no_model_even_for_its_types():
    """format/model.py -> schema.py -> tree.py: the tree reads a node's name and parent name
    through a protocol, so no import (not one under TYPE_CHECKING) goes back to the model."""
    import ast
    import inspect

    from sodschema.format import tree

    imported = set()
    for node in ast.walk(ast.parse(inspect.getsource(tree))):
        if isinstance(node, ast.ImportFrom):
            imported.add(node.module or "")
        elif isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names)
    assert not {m for m in imported if m.split(".")[-1] in ("model", "schema", "records")}, imported
