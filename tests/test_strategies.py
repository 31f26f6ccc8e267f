"""The Hypothesis strategies: derived from the schema, per version, at both levels, bounded,
shrinking; and the codec properties they exist to check.

Everything here runs under the ``ci`` profile of ``conftest.py`` (few examples, derandomized,
no database, no deadline); ``HYPOTHESIS_PROFILE=fuzz`` runs the same properties for longer.
"""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from construct import Int8ul, Int16ul, Struct, this
from hypothesis import HealthCheck, Phase, given, note, settings
from hypothesis import find as hypothesis_find
from hypothesis import strategies as st

from sodschema import SodError, build, parse, sizeof
from sodschema.format.hints import Hinted
from sodschema.format.model import NodeType, Sod, identity_matrix
from sodschema.format.blocks import INDEX, VEC3, BulkArray, Count, Float32, Guard, Identifier, IntEnumField, Items, VersionField
from sodschema.semantics.scene import matrix34, mesh_groups, node_mesh
from sodschema.format.schema import NAME_CHARACTERS
from sodschema.derived.strategies import DEFAULT_SIZES, Sizes, from_schema, sod_files, sods
from sodschema.format.meshtables import has_mesh_tables, table_mismatches
from sodschema.format.versions import MAGICS, SUPPORTED, since, version_named
from conftest import corpus_files, need

REPO = Path(__file__).resolve().parents[1]
LEVELS = [pytest.param(True, id="plausible"), pytest.param(False, id="structural")]
FIND = settings(max_examples=300, database=None, deadline=None, derandomize=True,
                suppress_health_check=list(HealthCheck))


def find(strategy, condition):
    """The smallest example Hypothesis shrinks to (deterministic under these settings)."""
    return hypothesis_find(strategy, condition, settings=FIND)


# --------------------------------------------------------------------------------------------
# derived from the schema: a schema of our own that gains a field


def _small_schema(*, gains_field: bool) -> Struct:
    """A schema of our primitives, shaped like a SOD section: a version, a counted list of
    records holding a name, an enum, a counted float array and an index array into it."""
    point = [
        "name" / Hinted(Identifier(), text="xyz", min_length=1, unique=True),
        "kind" / Hinted(IntEnumField(Int16ul, NodeType), values=(int(NodeType.MESH),)),
        "count" / Count(Int16ul, "positions"),
        "positions" / Hinted(BulkArray(VEC3, this.count), size="vertices", floats=(-1.0, 1.0)),
        "index_count" / Count(Int8ul, "indices"),
        "indices" / Hinted(BulkArray(INDEX, this.index_count), indexes=("positions",)),
    ]
    if gains_field:
        point.append("weight" / Guard(since("1.9"), Hinted(Float32(), floats=(0.0, 1.0)), "before 1.9"))
    return Struct(
        "version" / VersionField(),
        "point_count" / Count(Int16ul, "points"),
        "points" / Hinted(Items(this.point_count, Struct(*point)), size="nodes"),
    )


def _examples(strategy, n: int = 25) -> list:
    """``n`` examples of ``strategy``, the same ones every run."""
    out: list = []

    @settings(max_examples=n, database=None, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def collect(value):
        out.append(value)

    collect()
    return out


@pytest.mark.parametrize("plausible", LEVELS)
def test_a_field_added_to_a_schema_is_generated_with_no_change_to_the_strategies(plausible):
    before = _small_schema(gains_field=False)
    after = _small_schema(gains_field=True)
    sizes = Sizes(knobs={"nodes": 3, "vertices": 4})
    old = _examples(from_schema(before, version="1.93", plausible=plausible, sizes=sizes))
    new = _examples(from_schema(after, version="1.93", plausible=plausible, sizes=sizes))
    old_points = [p for v in old for p in v.points]
    new_points = [p for v in new for p in v.points]
    assert old_points and new_points
    assert all("weight" not in p for p in old_points)
    assert all(isinstance(p.weight, np.float32) for p in new_points)
    if plausible:
        assert all(0.0 <= p.weight <= 1.0 for p in new_points)
    # what was drawn builds with the schema it was drawn from, and parses back
    for value in new:
        data = after.build(value)
        assert _same_points(after.parse(data).points, value.points)
    # and the version condition beside the new field is honoured: before 1.9 it is absent
    early = _examples(from_schema(after, version="1.8", plausible=plausible, sizes=sizes), 10)
    assert all(p.weight is None for v in early for p in v.points)


def _same_points(parsed, drawn) -> bool:
    """The drawn fields (counts are left to build) parse back to the same values and bits."""
    def flat(p, keys):
        return {k: (p[k].tobytes() if isinstance(p[k], (np.ndarray, np.generic)) else p[k]) for k in keys}

    return len(parsed) == len(drawn) and all(flat(a, list(b)) == flat(b, list(b)) for a, b in zip(parsed, drawn))


def test_hints_beside_the_fields_decide_the_plausible_distribution():
    schema = _small_schema(gains_field=False)
    sizes = Sizes(knobs={"nodes": 3, "vertices": 4})
    for value in _examples(from_schema(schema, version="1.8", plausible=True, sizes=sizes)):
        names = [p.name for p in value.points]
        assert len(set(names)) == len(names)  # unique=True
        for p in value.points:
            assert p.name and set(p.name) <= set("xyz")  # text=, min_length=
            assert p.kind == NodeType.MESH  # values=
            assert len(p.positions) <= 4  # size="vertices"
            assert np.all(np.abs(p.positions) <= 1.0)  # floats=
            assert np.all(p.indices < len(p.positions))  # indexes=
    # structural ignores the hints: the enum reaches values outside NodeType, names any byte
    structural = from_schema(schema, version="1.8", plausible=False, sizes=sizes)
    odd = find(structural, lambda v: any(int(p.kind) not in {int(m) for m in NodeType} for p in v.points))
    assert [int(p.kind) for p in odd.points] == [2]  # the smallest value that is no NodeType
    strange = find(structural, lambda v: any(set(p.name) - set("xyz") for p in v.points))
    assert len(strange.points) == 1 and len(strange.points[0].name) == 1


# --------------------------------------------------------------------------------------------
# the codec properties, for every supported version at both levels


@pytest.mark.parametrize("plausible", LEVELS)
@pytest.mark.parametrize("version", SUPPORTED)
def test_build_then_parse_gives_the_object_back_and_sizeof_is_the_length(version, plausible):
    @given(sods(version, plausible))
    def check(sod):
        assert sod.version == version
        data = build(sod)
        assert sizeof(sod) == len(data)
        assert parse(data) == sod
        assert build(parse(data)) == data

    check()


@pytest.mark.parametrize("version", SUPPORTED)
def test_sod_files_are_the_built_bytes_of_sods(version):
    @given(sod_files(version, plausible=False, max_nodes=3))
    def check(data):
        sod = parse(data)
        assert sod.version == version and len(sod.nodes) <= 3
        assert build(sod) == data

    check()


_MUTATION = st.tuples(st.sampled_from(["flip", "set", "insert", "delete", "truncate"]),
                      st.integers(0, 1 << 20), st.binary(min_size=1, max_size=4))


def _mutate(data: bytes, mutations) -> bytes:
    out = bytearray(data)
    for kind, where, value in mutations:
        if not out:
            break
        at = where % len(out)
        if kind == "flip":
            out[at] ^= 1 << (value[0] % 8)
        elif kind == "set":
            out[at:at + len(value)] = value
        elif kind == "insert":
            out[at:at] = value
        elif kind == "delete":
            del out[at:at + len(value)]
        else:
            del out[at:]
    return bytes(out)


def _parses_and_builds_back_or_raises_sod_error(data: bytes) -> bool:
    """The invariant for bytes of any origin: parse returns or raises SodError, nothing
    else; what parses builds back to exactly those bytes. Returns whether it parsed."""
    try:
        sod = parse(data)
    except SodError as exc:
        assert exc.offset is None or 0 <= exc.offset <= len(data)
        return False
    assert build(sod) == data
    assert sizeof(sod) == len(data)
    return True


@pytest.mark.parametrize("plausible", LEVELS)
@pytest.mark.parametrize("version", SUPPORTED)
def test_mutated_generated_bytes_that_parse_build_back_identical(version, plausible):
    @settings(max_examples=20)
    @given(sod_files(version, plausible, max_nodes=3), st.lists(_MUTATION, min_size=1, max_size=3))
    def check(data, mutations):
        mutated = _mutate(data, mutations)
        note(f"mutated: {mutated.hex()}")
        _parses_and_builds_back_or_raises_sod_error(mutated)

    check()


def _smallest_per_version() -> list:
    """The smallest real file of each supported version (fast to mutate and re-parse)."""
    params = corpus_files()
    files = [p.values[0] for p in params]
    if any(f is None for f in files):
        return params  # the skip (corpus unset) or the failure (corpus missing) param
    smallest: dict = {}
    for f in files:
        if f.version not in smallest or f.size < smallest[f.version].size:
            smallest[f.version] = f
    return [pytest.param(f, id=f"{v}-{f.name}") for v, f in sorted(smallest.items())]


@pytest.mark.parametrize("corpus_file", _smallest_per_version())
def test_mutated_real_bytes_that_parse_build_back_identical(corpus_file):
    original = need(corpus_file).read()
    assert _parses_and_builds_back_or_raises_sod_error(original)
    parsed = []

    @settings(max_examples=40)
    @given(st.lists(_MUTATION, min_size=1, max_size=3))
    def check(mutations):
        parsed.append(_parses_and_builds_back_or_raises_sod_error(_mutate(original, mutations)))

    check()
    assert len(parsed) >= 10 and any(parsed)  # the build-back half of the property ran too


@settings(max_examples=60)
@given(st.one_of(
    st.binary(max_size=64),
    # a valid header, then anything: reaches the sections, not just the magic check
    st.tuples(st.sampled_from(MAGICS), st.sampled_from([version_named(v).raw for v in SUPPORTED]),
              st.binary(max_size=96)).map(b"".join),
))
def test_any_bytes_parse_or_raise_sod_error_and_nothing_else(data):
    _parses_and_builds_back_or_raises_sod_error(data)


# --------------------------------------------------------------------------------------------
# the plausible level: what the game could load


def _strings(value, skip=("version",)):
    """Every str in a record tree, found by walking the dataclasses (no field list here)."""
    if isinstance(value, str):
        yield value
    elif isinstance(value, list):
        for item in value:
            yield from _strings(item, skip)
    elif dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            if f.name not in skip:
                yield from _strings(getattr(value, f.name), skip)


def _validator():
    """``sodschema.semantics.checks.validate`` where another part of the project has landed it."""
    try:
        return importlib.import_module("sodschema.semantics.checks").validate
    except (ImportError, AttributeError):
        return None


def plausibility_problems(sod: Sod) -> list[str]:
    """What keeps the game from loading ``sod``, checked here independently of the hints."""
    problems = []
    real_magic = version_named(sod.version).magic
    if real_magic is not None and sod.magic != real_magic.decode("latin-1"):
        problems.append(f"magic {sod.magic!r}: real {sod.version} files carry {real_magic!r}")
    nodes = sod.nodes
    if not nodes:
        return ["no nodes"]
    roots = [i for i, n in enumerate(nodes) if n.parent == ""]
    if roots != [0]:
        problems.append(f"roots at {roots}, expected the first node only")
    for i, node in enumerate(nodes[1:], 1):
        earlier = {n.name for n in nodes[:i]}
        if node.parent not in earlier:
            problems.append(f"node {i} {node.name!r}: parent {node.parent!r} is not an earlier node")
    names = [n.name for n in nodes]
    if len(set(names)) != len(names):
        problems.append(f"node names repeat: {names}")
    materials = {m.name for m in sod.lighting_materials}
    defined: list = []  # where tables follow the meshes a material may be defined again, alike
    for m in sod.lighting_materials:
        if m not in defined:
            defined.append(m)
    if len(materials) != (len(defined) if has_mesh_tables(sod) else len(sod.lighting_materials)):
        problems.append("lighting material names repeat")
    for node in nodes:
        mesh = node_mesh(sod, node)
        if node.mesh_name is None and (mesh is not None) != (node.node_type == NodeType.MESH):
            problems.append(f"node {node.name!r}: mesh payload does not match its type")
        if node.mesh_name and mesh is None:
            problems.append(f"node {node.name!r}: names mesh {node.mesh_name!r}, which the mesh list does not hold")
        if mesh is None:
            continue
        for polygon in mesh.polygons or ():
            if len(polygon.corners) < 3:
                problems.append(f"{node.name!r}: a polygon of {len(polygon.corners)} corners")
        for group in mesh_groups(mesh):
            if group.lighting_material not in materials | {""}:
                problems.append(f"{node.name!r}: lighting material {group.lighting_material!r} is not defined")
            if group.faces.size and (group.faces[..., 0].max() >= len(mesh.vertices)
                                     or group.faces[..., 1].max() >= len(mesh.texcoords)):
                problems.append(f"{node.name!r}: a face index is out of range")
        if mesh.end_indices is not None and mesh.end_indices.size and mesh.end_indices.max() >= len(mesh.vertices):
            problems.append(f"{node.name!r}: an end index is out of range")
        if not np.all(np.isfinite(mesh.vertices)) or not np.all(np.isfinite(mesh.texcoords)):
            problems.append(f"{node.name!r}: vertices or texcoords not finite")
    channels = sod.animation_channels or []
    matrices = [matrix34(n.local_transform) for n in nodes] + [k for c in channels if c.keys.ndim == 3 for k in c.keys]
    for n in nodes:
        if n.local_transform.shape == (4, 4) and n.local_transform[:, 3].tolist() != [0, 0, 0, 1]:
            problems.append(f"a 16-FLOAT transform's fourth column is {n.local_transform[:, 3].tolist()}")
    if table_mismatches(sod):
        problems.append(f"tables do not follow the meshes: {table_mismatches(sod)}")
    for m in matrices:
        r = m[:3].astype(np.float64)
        if not np.all(np.isfinite(m)) or np.abs(r @ r.T - np.eye(3)).max() > 1e-3:
            problems.append(f"a transform is not a rotation and a position: {m.tolist()}")
    for channel in channels:
        if channel.node not in names:
            problems.append(f"animation channel for missing node {channel.node!r}")
    for reference in sod.animation_references or ():
        if reference.node not in names:
            problems.append(f"animation reference to missing node {reference.node!r}")
    for text in _strings(sod):
        if not set(text) <= set(NAME_CHARACTERS):
            problems.append(f"name {text!r} has characters outside the game's set")
    return problems


@pytest.mark.parametrize("version", SUPPORTED)
def test_plausible_files_are_what_the_game_could_load(version):
    @settings(max_examples=25)
    @given(sods(version, plausible=True))
    def check(sod):
        assert plausibility_problems(sod) == []

    check()


def _tiny_plausible() -> Sod:
    """A small plausible file, written out by hand."""
    from sodschema import LightingMaterial, Mesh, Node, VertexLightingGroup

    mesh = Mesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], texcoords=[[0, 0], [1, 0]],
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="hull", faces=[[[0, 0], [1, 1], [2, 1]]])])
    return Sod(lighting_materials=[LightingMaterial(name="hull")],
               nodes=[Node(name="root"), Node(node_type=NodeType.MESH, name="hull_0", parent="root", mesh=mesh)])


@pytest.mark.parametrize("breakage, words", [
    (lambda s: setattr(s.nodes[1], "parent", ""), "roots at"),
    (lambda s: setattr(s.nodes[1], "parent", "nowhere"), "not an earlier node"),
    (lambda s: s.nodes.reverse(), "roots at"),
    (lambda s: setattr(s.nodes[1], "name", "root"), "names repeat"),
    (lambda s: setattr(s.nodes[1].mesh.vertex_lighting_groups[0], "lighting_material", "gone"), "not defined"),
    (lambda s: s.nodes[1].mesh.vertex_lighting_groups[0].faces.__setitem__((0, 2, 0), 3), "out of range"),
    (lambda s: s.nodes[1].mesh.vertex_lighting_groups[0].faces.__setitem__((0, 2, 1), 2), "out of range"),
    (lambda s: setattr(s.nodes[0], "name", "r\u00f6\u00f6t"), "outside the game's set"),
    (lambda s: setattr(s, "magic", "StarTrekDB"), "real 1.8 files carry"),
    (lambda s: s.nodes[0].local_transform.__setitem__((0, 0), 2.0), "not a rotation"),
])
def test_the_plausibility_check_itself_can_fail(breakage, words):
    sod = _tiny_plausible()
    assert plausibility_problems(sod) == []
    breakage(sod)
    assert any(words in p for p in plausibility_problems(sod))


@pytest.mark.parametrize("version", SUPPORTED)
def test_plausible_files_pass_validation(version):
    validate = _validator()
    if validate is None:
        pytest.skip("sodschema.semantics.checks (semantic checks, issue 5) has not landed yet")

    @settings(max_examples=15)
    @given(sods(version, plausible=True))
    def check(sod):
        errors = [f for f in validate(sod) if getattr(f, "severity", None) == "error"]
        assert errors == []
        # what the hints state is what plausible generation keeps to: none of their checks fires
        from sodschema.format.schema import SOD
        from sodschema.semantics.checks import check_hints

        assert check_hints(SOD, sod) == []

    check()


# --------------------------------------------------------------------------------------------
# size knobs and shrinking


@pytest.mark.parametrize("plausible", LEVELS)
@pytest.mark.parametrize("version", ["1.4", "1.8", "1.93"])
def test_size_knobs_bound_what_is_generated(version, plausible):
    knobs = dict(max_nodes=2, max_vertices=3, max_groups=1, max_faces=2, max_items=1, max_name=4)

    @given(sods(version, plausible, **knobs))
    def check(sod):
        assert len(sod.nodes) <= 2
        for node in sod.nodes:
            if node.mesh is not None:
                assert len(node.mesh.vertices) <= 3 and len(node.mesh.texcoords) <= 3
                assert len(node.mesh.vertex_lighting_groups) <= 1
                assert all(len(g.faces) <= 2 for g in node.mesh.vertex_lighting_groups)
                assert len(node.mesh.end_indices) <= 1
        for items in (sod.lighting_materials, sod.animation_channels, sod.animation_references or [],
                      sod.legacy_table or []):
            assert len(items) <= 1
        assert all(len(text) <= 4 for text in _strings(sod, skip=("version", "magic", "texture_material")))

    check()


def test_size_knobs_are_reached_not_only_respected():
    first = settings(FIND, max_examples=2000, phases=[Phase.generate])  # the first found, unshrunk
    strategy = sods("1.8", max_nodes=3, max_vertices=5)
    assert len(hypothesis_find(strategy, lambda s: len(s.nodes) == 3, settings=first).nodes) == 3
    hypothesis_find(strategy, lambda s: any(n.mesh is not None and len(n.mesh.vertices) == 5 for n in s.nodes),
                    settings=first)


def test_defaults_and_bad_knobs():
    assert DEFAULT_SIZES["nodes"] >= 1
    with pytest.raises(ValueError, match="max_vertices"):
        sods(max_vertices=-1)
    with pytest.raises(ValueError, match="root node"):
        sods(plausible=True, max_nodes=0)
    with pytest.raises(ValueError, match="unsupported version"):
        sods(version="1.3")
    assert _examples(sods(plausible=False, max_nodes=0), 5)[0].nodes == []
    versions = {s.version for s in _examples(sods(version=None, plausible=False, max_nodes=1), 60)}
    assert len(versions) > 1 and versions <= set(SUPPORTED)


def test_a_failing_property_shrinks_to_a_single_small_mesh():
    # "every file has no mesh node" is false; the counterexample shrinks to one empty mesh node
    smallest = find(sods("1.8"), lambda s: any(n.mesh is not None for n in s.nodes))
    assert len(smallest.nodes) == 1
    (node,) = smallest.nodes
    assert node.node_type == NodeType.MESH and len(node.name) == 1
    assert len(node.mesh.vertices) == 0 and node.mesh.vertex_lighting_groups == []
    assert smallest.lighting_materials == [] and smallest.animation_channels == []
    assert smallest.animation_references == []
    assert np.array_equal(node.local_transform, identity_matrix())  # no rotation, at the origin


def test_a_failing_property_about_faces_shrinks_to_one_triangle():
    smallest = find(sods("1.93", max_nodes=2), lambda s: any(len(g.faces) for n in s.nodes if n.mesh
                                                             for g in n.mesh.vertex_lighting_groups))
    (mesh,) = [n.mesh for n in smallest.nodes if n.mesh is not None]
    assert len(smallest.nodes) <= 2  # the mesh is the root, or the root's one child
    (group,) = mesh.vertex_lighting_groups
    assert group.faces.shape == (1, 3, 2) and not group.faces.any()
    assert len(mesh.vertices) == 1 and len(mesh.texcoords) == 1
    assert group.lighting_material == ""  # (an unused material may survive: a local minimum)


# --------------------------------------------------------------------------------------------
# the benchmark script runs (correctness only: its numbers are not checked)


def test_strategies_benchmark_runs():
    done = subprocess.run([sys.executable, str(REPO / "bench" / "strategies.py"), "--examples", "3",
                           "--versions", "1.8"], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert done.returncode == 0, done.stderr
    assert "plausible" in done.stdout and "structural" in done.stdout
    assert "examples/s" in done.stdout
