"""Broken and hostile glTF: every failure of the import is a SodError naming the JSON path.

Each case below breaks one thing of a small valid GLB (our export of ``examples/shuttle.sod``):
the JSON, the GLB header and chunks, accessors and buffer views out of bounds, component types
the specification forbids, indices beyond their vertices, node cycles, non-finite numbers,
counts larger than the buffers. Each must raise a :class:`SodError` subclass whose ``path``
names the JSON value at fault (``meshes[0].primitives[0].attributes.POSITION``,
``accessors[2].count`` ...), and allocate no more than a few times the input (tracemalloc, as
``tests/test_hostile.py`` does for SOD). A sweep then replaces every value of the JSON with
values of the wrong kind. Resources load only from ``data:`` URIs and files in the glTF's own
folder: no ``..``, no absolute path, no URL scheme, no symbolic link out of it, no network.
"""

from __future__ import annotations

import copy
import json
import socket
import struct
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from glb import LITERAL, join, split
from test_hostile import peak_allocation

import sodschema

pytest.importorskip("pygltflib")

from sodschema.base.errors import SodError  # noqa: E402
from sodschema.gltf import from_gltf, load_gltf, to_gltf  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SHUTTLE = REPO / "examples" / "shuttle.sod"

MEMORY_BOUND = 256 * 1024
"""Bytes an import of a small file may allocate besides 8 per input byte: its model, numpy's
arrays of it, the JSON objects. Trusting a hostile count would need far more (2**32 floats)."""


def _base() -> tuple[dict, bytes]:
    return split(to_gltf(sodschema.load(SHUTTLE), binary=True).files["model.glb"])


BASE_DOC, BASE_BIN = _base()
PRIM = "meshes[0].primitives[0]"
POSITION = BASE_DOC["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
INDICES = BASE_DOC["meshes"][0]["primitives"][0]["indices"]
POSITION_VIEW = BASE_DOC["accessors"][POSITION]["bufferView"]
INDEX_VIEW = BASE_DOC["accessors"][INDICES]["bufferView"]
NODE = {n["name"]: i for i, n in enumerate(BASE_DOC["nodes"])}
"""glTF node index by name (the shuttle's names are unique)."""
ROOT, HARDPOINTS, HP01, DAMAGE, HULL = (NODE[n] for n in ("root", "hardpoints", "hp01", "damage", "m_hull"))


def _peak(data: bytes) -> tuple[int, SodError | None]:
    return peak_allocation(lambda: from_gltf(data), warm=lambda: from_gltf(_VALID))


def _glb(edit=None, binary_edit=None) -> bytes:
    doc, binary = copy.deepcopy(BASE_DOC), bytearray(BASE_BIN)
    if edit is not None:
        edit(doc)
    if binary_edit is not None:
        binary_edit(doc, binary)
    return join(doc, bytes(binary), set_length=False)  # the edit says what buffers[0] claims


def _set(path: str, value):
    """An edit setting the JSON value at ``path`` (``accessors[0].count``) to ``value``."""
    def edit(doc):
        target, last = _walk(doc, path)
        target[last] = value
    return edit


def _walk(doc, path: str):
    parts = []
    for piece in path.split("."):
        name, *indexes = piece.replace("]", "").split("[")
        parts.append(name)
        parts.extend(int(i) for i in indexes)
    target = doc
    for p in parts[:-1]:
        target = target[p]
    return target, parts[-1]


def _literal(path: str, value, literal: str) -> _Raw:
    """The base file with ``value`` at ``path``, in which :data:`glb.LITERAL` is ``literal``."""
    doc = copy.deepcopy(BASE_DOC)
    target, last = _walk(doc, path)
    target[last] = value
    return _Raw(join(doc, BASE_BIN, set_length=False, literal=literal))


def _json_chunk(text: bytes) -> bytes:
    text += b" " * (-len(text) % 4)
    return struct.pack("<4sII", b"glTF", 2, 20 + len(text)) + struct.pack("<I4s", len(text), b"JSON") + text


def _poke_index(doc, binary):
    view = doc["bufferViews"][INDEX_VIEW]
    struct.pack_into("<H", binary, view.get("byteOffset", 0) + 2, 0xFFFF)


def _poke_nan(doc, binary):
    view = doc["bufferViews"][POSITION_VIEW]
    struct.pack_into("<f", binary, view.get("byteOffset", 0) + 4, float("nan"))


def _poke_inf(doc, binary):
    view = doc["bufferViews"][POSITION_VIEW]
    struct.pack_into("<f", binary, view.get("byteOffset", 0) + 8, float("-inf"))


def _cycle(doc):
    doc["nodes"][HULL]["children"] = [ROOT]  # m_hull, below root, gets root as its child


def _self_child(doc):
    doc["nodes"][HARDPOINTS]["children"].append(HARDPOINTS)


def _two_parents(doc):
    doc["nodes"][DAMAGE]["children"].append(HP01)  # hp01 below hardpoints and below damage


def _sparse_huge(doc):
    doc["accessors"][POSITION]["sparse"] = {"count": 2 ** 31, "indices": {"bufferView": INDEX_VIEW, "componentType": 5123},
                                            "values": {"bufferView": POSITION_VIEW}}


def _sparse_index_out_of_range(doc, binary):
    binary.extend(struct.pack("<HH", 1, 60000))
    doc["buffers"][0]["byteLength"] = len(binary)
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(binary) - 4, "byteLength": 4})
    doc["accessors"][POSITION]["sparse"] = {"count": 2, "indices": {"bufferView": len(doc["bufferViews"]) - 1,
                                                                   "componentType": 5123},
                                            "values": {"bufferView": POSITION_VIEW}}


def _zeros_huge(doc):
    accessor = doc["accessors"][POSITION]
    accessor.pop("bufferView")
    accessor.pop("byteOffset", None)
    accessor["count"] = 2 ** 31


def _huge_zeros_with_sparse(doc):
    _zeros_huge(doc)
    doc["accessors"][POSITION]["sparse"] = {"count": 1, "indices": {"bufferView": INDEX_VIEW, "componentType": 5123},
                                            "values": {"bufferView": POSITION_VIEW}}


def _bin_shorter_than_buffer() -> bytes:
    """The BIN chunk 200 bytes shorter than ``buffers[0].byteLength`` says."""
    return join(copy.deepcopy(BASE_DOC), BASE_BIN[:-200], set_length=False)


class _Raw(bytes):
    """A case given as the whole input (not an edit of the base file)."""


_VALID = _glb()
CASES = {
    # JSON
    "json truncated": (_Raw(_json_chunk(b'{"asset": {"version": "2.0"')), ["glb"]),
    "json not an object": (_Raw(_json_chunk(b"[1, 2]")), ["glb"]),
    "json not utf-8": (_Raw(_json_chunk(b'{"asset": "\xff\xfe"}')), ["glb"]),
    "json nested 100000 deep": (_Raw(_json_chunk(b"[" * 100000 + b"]" * 100000)), ["glb"]),
    "json NaN literal": (_Raw(_json_chunk(json.dumps({"asset": {"version": "2.0"},
                                                      "nodes": [{"translation": [float("nan"), 0, 0]}]}).encode())),
                         ["glb"]),
    "gltf text not json": (_Raw(b"\xef\xbb\xbfnot json at all"), [""]),
    "json asset missing": (_Raw(_json_chunk(b"{}")), ["asset"]),
    "json asset version 1.0": (_set("asset.version", "1.0"), ["asset.version"]),
    # GLB container
    "glb too short": (_Raw(_VALID[:10]), ["glb"]),
    "glb version 1": (_Raw(_VALID[:4] + struct.pack("<I", 1) + _VALID[8:]), ["glb"]),
    "glb length too long": (_Raw(_VALID[:8] + struct.pack("<I", len(_VALID) + 8) + _VALID[12:]), ["glb"]),
    "glb length too short": (_Raw(_VALID[:8] + struct.pack("<I", len(_VALID) - 8) + _VALID[12:]), ["glb"]),
    "glb file cut short": (_Raw(_VALID[:-9]), ["glb"]),
    "glb json chunk length past the end": (_Raw(_VALID[:12] + struct.pack("<I", len(_VALID)) + _VALID[16:]), ["glb"]),
    "glb json chunk length 0xffffffff": (_Raw(_VALID[:12] + struct.pack("<I", 0xFFFFFFFF) + _VALID[16:]), ["glb"]),
    "glb first chunk is not json": (_Raw(_VALID[:16] + b"BIN\0" + _VALID[20:]), ["glb"]),
    "glb binary chunk shorter than the buffer": (_Raw(_bin_shorter_than_buffer()), ["buffers[0]"]),
    # buffers, views, accessors out of bounds
    "buffer byteLength 2**40": (_set("buffers[0].byteLength", 2 ** 40), ["buffers[0]"]),
    "view past its buffer": (_set(f"bufferViews[{POSITION_VIEW}].byteLength", 1 << 20), [f"bufferViews[{POSITION_VIEW}]"]),
    "view offset past its buffer": (_set(f"bufferViews[{POSITION_VIEW}].byteOffset", 1 << 30), [f"bufferViews[{POSITION_VIEW}]"]),
    "view negative length": (_set(f"bufferViews[{POSITION_VIEW}].byteLength", -4), [f"bufferViews[{POSITION_VIEW}]"]),
    "view stride too small": (_set(f"bufferViews[{POSITION_VIEW}].byteStride", 4), [f"bufferViews[{POSITION_VIEW}]", f"accessors[{POSITION}]"]),
    "view stride not a multiple of 4": (_set(f"bufferViews[{POSITION_VIEW}].byteStride", 14), [f"bufferViews[{POSITION_VIEW}]"]),
    "view of a buffer that does not exist": (_set(f"bufferViews[{POSITION_VIEW}].buffer", 7), [f"bufferViews[{POSITION_VIEW}].buffer"]),
    "accessor count past its view": (_set(f"accessors[{POSITION}].count", 61), [f"accessors[{POSITION}]"]),
    "accessor count 2**32-1": (_set(f"accessors[{POSITION}].count", 2 ** 32 - 1), [f"accessors[{POSITION}]"]),
    "accessor count negative": (_set(f"accessors[{POSITION}].count", -1), [f"accessors[{POSITION}]"]),
    "accessor offset past its view": (_set(f"accessors[{POSITION}].byteOffset", 4096), [f"accessors[{POSITION}]"]),
    "accessor offset not aligned": (_set(f"accessors[{POSITION}].byteOffset", 2), [f"accessors[{POSITION}]"]),
    "accessor of a view that does not exist": (_set(f"accessors[{POSITION}].bufferView", 99), [f"accessors[{POSITION}].bufferView"]),
    "attribute accessor that does not exist": (_set(f"{PRIM}.attributes.POSITION", 999), [f"{PRIM}.attributes.POSITION"]),
    "indices accessor that does not exist": (_set(f"{PRIM}.indices", 999), [f"{PRIM}.indices"]),
    "zero-filled accessor of 2**31 positions": (_zeros_huge, [f"accessors[{POSITION}]", f"{PRIM}.attributes.POSITION"]),
    "2**31 zeros with a sparse element": (_huge_zeros_with_sparse, [f"accessors[{POSITION}]", f"{PRIM}.attributes.POSITION"]),
    "sparse count 2**31": (_sparse_huge, [f"accessors[{POSITION}].sparse"]),
    "sparse index past the count": ((None, _sparse_index_out_of_range), [f"accessors[{POSITION}].sparse"]),
    # component types and types the specification forbids
    "position of unsigned ints": (_set(f"accessors[{POSITION}].componentType", 5125), [f"{PRIM}.attributes.POSITION", f"accessors[{POSITION}]"]),
    "position of vec2": (_set(f"accessors[{POSITION}].type", "VEC2"), [f"{PRIM}.attributes.POSITION", f"accessors[{POSITION}]"]),
    "component type 5124 (int32)": (_set(f"accessors[{POSITION}].componentType", 5124), [f"accessors[{POSITION}].componentType"]),
    "accessor type VEC5": (_set(f"accessors[{POSITION}].type", "VEC5"), [f"accessors[{POSITION}].type"]),
    "float indices": (_set(f"accessors[{INDICES}].componentType", 5126), [f"{PRIM}.indices", f"accessors[{INDICES}]"]),
    "signed byte indices": (_set(f"accessors[{INDICES}].componentType", 5120), [f"{PRIM}.indices", f"accessors[{INDICES}]"]),
    "normalised float": (_set(f"accessors[{POSITION}].normalized", True), [f"accessors[{POSITION}].normalized", f"{PRIM}.attributes.POSITION"]),
    "primitive mode 7": (_set(f"{PRIM}.mode", 7), [f"{PRIM}.mode"]),
    # indices, nodes
    "index beyond the vertices": ((None, _poke_index), [f"{PRIM}.indices"]),
    "node cycle": (_cycle, [f"nodes[{HULL}].children", f"nodes[{ROOT}]"]),
    "node its own child": (_self_child, [f"nodes[{HARDPOINTS}].children"]),
    "node with two parents": (_two_parents, [f"nodes[{DAMAGE}].children", f"nodes[{HP01}]"]),
    "child that does not exist": (_set(f"nodes[{ROOT}].children", [70000]), [f"nodes[{ROOT}].children"]),
    "scene node that does not exist": (_set("scenes[0].nodes", [5000]), ["scenes[0].nodes"]),
    "scene that does not exist": (_set("scene", 3), ["scene"]),
    "mesh that does not exist": (_set(f"nodes[{HULL}].mesh", 9), [f"nodes[{HULL}].mesh"]),
    "material that does not exist": (_set(f"{PRIM}.material", 9), [f"{PRIM}.material"]),
    # non-finite numbers
    "translation 1e999 (infinity in JSON)": (_literal(f"nodes[{HP01}].translation", [LITERAL, 0.0, 0.0], "1e999"),
                                             [f"nodes[{HP01}].translation"]),
    "matrix with -1e400": (_literal(f"nodes[{HP01}].matrix", [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, LITERAL], "-1e400"),
                           [f"nodes[{HP01}].matrix"]),
    "rotation of the wrong length": (_set(f"nodes[{HP01}].rotation", [0, 0, 1]), [f"nodes[{HP01}].rotation"]),
    "NaN in the positions": ((None, _poke_nan), [f"{PRIM}.attributes.POSITION", f"accessors[{POSITION}]"]),
    "infinity in the positions": ((None, _poke_inf), [f"{PRIM}.attributes.POSITION", f"accessors[{POSITION}]"]),
    "base colour of infinity": (_literal("materials[0].pbrMetallicRoughness.baseColorFactor", [LITERAL, 0, 0, 1], "1e999"),
                                ["materials[0].pbrMetallicRoughness.baseColorFactor"]),
}


def _input(case) -> bytes:
    if isinstance(case, _Raw):
        return bytes(case)
    if isinstance(case, tuple):
        return _glb(case[0], case[1])
    return _glb(case)


def test_the_base_file_imports():
    peak, error = _peak(_VALID)
    assert error is None
    assert peak < MEMORY_BOUND + 8 * len(_VALID)


@pytest.mark.parametrize("case", sorted(CASES))
def test_broken_gltf_is_a_sod_error_naming_the_json_path(case):
    """The error names one of the expected paths (the value at fault, or the reference to it)."""
    make, paths = CASES[case]
    data = _input(make)
    peak, error = _peak(data)
    assert error is not None, f"{case}: imported"
    assert any(error.path.startswith(p) for p in paths), f"{case}: path {error.path!r}, expected one of {paths}: {error}"
    assert error.reason and str(error)
    assert peak < MEMORY_BOUND + 8 * len(data), f"{case}: allocated {peak} bytes for {len(data)}"


def test_a_corpus_sized_file_is_bounded_too():
    """The bound scales with the input: a huge count in a file of 100 kB is refused as cheaply."""
    doc, binary = copy.deepcopy(BASE_DOC), BASE_BIN + b"\0" * 100_000
    doc["accessors"][POSITION]["count"] = 2 ** 31
    data = join(doc, binary)
    peak, error = _peak(data)
    assert error is not None and error.path.startswith(f"accessors[{POSITION}]")
    assert peak < MEMORY_BOUND + 8 * len(data)


WRONG_VALUES = [None, True, -1, 2 ** 40, 1e300, "x", [], {}, [None], {"x": 1}]


def _leaves(value, path=""):
    """Every value of the JSON with its path, containers included."""
    yield path, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, f"{path}.{k}" if path else k)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{path}[{i}]")


def test_every_json_value_replaced_by_the_wrong_kind_is_imported_or_a_sod_error():
    """Each value of the JSON (but the asset's free text) replaced by two of a null, a bool, a
    negative, a huge integer, a huge float, a string, an empty and a non-empty array and
    object (taking turns, so each kind meets every part of the file): the import succeeds with
    a model that has only finite numbers, or raises a SodError, nothing else."""
    cases = 0
    for k, (path, _) in enumerate(_leaves(BASE_DOC)):
        if not path or path.startswith(("asset.extras", "asset.generator")):
            continue
        for wrong in (WRONG_VALUES[k % len(WRONG_VALUES)], WRONG_VALUES[(k + 5) % len(WRONG_VALUES)]):
            doc = copy.deepcopy(BASE_DOC)
            target, last = _walk(doc, path)
            target[last] = copy.deepcopy(wrong)
            try:
                result = from_gltf(join(doc, BASE_BIN, set_length=False))
            except SodError as exc:
                assert exc.reason, (path, wrong)
            else:
                assert _finite(result.sod), (path, wrong)
            cases += 1
    assert cases > 500


def _finite(sod: sodschema.Sod) -> bool:
    arrays = [n.local_transform for n in sod.nodes]
    arrays += [a for n in sod.nodes if n.mesh is not None for a in (n.mesh.vertices, n.mesh.texcoords)]
    arrays += [np.array([*m.ambient, *m.diffuse, *m.specular, m.specular_power]) for m in sod.lighting_materials]
    arrays += [c.keys for c in sod.animation_channels] + [np.float32(c.period) for c in sod.animation_channels]
    return all(np.all(np.isfinite(np.asarray(a, dtype=np.float64))) for a in arrays)


@pytest.mark.parametrize("path", [f"nodes[{HP01}].translation", f"nodes[{HP01}].scale",
                                  "materials[0].pbrMetallicRoughness.baseColorFactor"])
def test_a_number_beyond_float32_is_refused_not_made_infinite(path):
    """JSON numbers are doubles; SOD's are float32. 1e300 is finite in the JSON and infinite as
    a float32: refused, naming the value (or imported as a finite number, never as infinity)."""
    doc = copy.deepcopy(BASE_DOC)
    target, last = _walk(doc, path)
    value = [1e300, 1.0, 1.0] + ([1.0] if "Color" in path else [])
    target[last] = value
    try:
        result = from_gltf(join(doc, BASE_BIN, set_length=False))
    except SodError as exc:
        assert exc.path.startswith(path), exc
    else:
        assert _finite(result.sod)


def test_truncations_of_the_file_are_sod_errors():
    for n in list(range(64)) + list(range(64, len(_VALID), 97)):
        with pytest.raises(SodError):
            from_gltf(_VALID[:n])


# --------------------------------------------------------------------------------------------
# resources


def _gltf_with_buffer_uri(folder: Path, uri: str, *, write_bin: str | None = "model.bin") -> Path:
    doc = copy.deepcopy(BASE_DOC)
    doc["buffers"] = [{"byteLength": len(BASE_BIN), "uri": uri}]
    if write_bin:
        (folder / write_bin).write_bytes(BASE_BIN)
    path = folder / "model.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_a_bin_file_beside_the_gltf_is_read(tmp_path):
    sod = load_gltf(_gltf_with_buffer_uri(tmp_path, "model.bin")).sod
    assert sod == from_gltf(_VALID).sod
    encoded = tmp_path / "sub dir"
    encoded.mkdir()
    (encoded / "my model.bin").write_bytes(BASE_BIN)
    assert load_gltf(_gltf_with_buffer_uri(encoded, "my%20model.bin", write_bin=None)).sod == sod


@pytest.fixture
def no_network(monkeypatch):
    """Any attempt to open a connection or a URL fails the test."""
    def refuse(*args, **kwargs):
        raise AssertionError(f"the import tried the network: {args!r}")
    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(urllib.request, "urlopen", refuse)


OUTSIDE_URIS = ["../model.bin", "sub/../../model.bin", "%2e%2e/model.bin", "..%2fmodel.bin", "..\\model.bin",
                "/etc/passwd", "%2Fetc%2Fpasswd", "\\\\server\\share\\model.bin", "C:\\model.bin", "C:/model.bin",
                "file:///etc/passwd", "http://127.0.0.1:9/model.bin", "https://example.com/model.bin",
                "ftp://example.com/model.bin", "//example.com/model.bin", "model.bin\0.png"]


@pytest.mark.parametrize("uri", OUTSIDE_URIS)
def test_a_buffer_outside_the_folder_is_refused(tmp_path, uri, no_network):
    inner = tmp_path / "inner"
    inner.mkdir()
    (tmp_path / "model.bin").write_bytes(BASE_BIN)  # the file the .. would reach
    path = _gltf_with_buffer_uri(inner, uri, write_bin=None)
    with pytest.raises(SodError) as caught:
        load_gltf(path)
    assert caught.value.path.startswith("buffers[0]"), caught.value


@pytest.mark.parametrize("uri", ["../texture.png", "/etc/passwd", "http://127.0.0.1:9/t.png", "file:///etc/hostname"])
def test_an_image_outside_the_folder_is_never_read(tmp_path, uri, no_network):
    """An image that would be read from outside: a SodError naming the image, or a note, and
    in either case nothing outside the folder reaches the result."""
    inner = tmp_path / "inner"
    inner.mkdir()
    secret = b"\x89PNG\r\n\x1a\n outside the folder"
    (tmp_path / "texture.png").write_bytes(secret)
    doc = copy.deepcopy(BASE_DOC)
    doc["buffers"] = [{"byteLength": len(BASE_BIN), "uri": "model.bin"}]
    (inner / "model.bin").write_bytes(BASE_BIN)
    doc["images"] = [{"uri": uri, "name": "shuttle"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    (inner / "model.gltf").write_text(json.dumps(doc))
    try:
        result = load_gltf(inner / "model.gltf")
    except SodError as exc:
        assert exc.path.startswith("images[0]"), exc
        return
    assert all(secret not in image for image in result.images.values())
    assert any("images[0]" in note for note in result.notes), result.notes


def test_a_symbolic_link_out_of_the_folder_is_refused(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "model.bin").write_bytes(BASE_BIN)
    inner = tmp_path / "inner"
    inner.mkdir()
    (inner / "link.bin").symlink_to(outside / "model.bin")
    path = _gltf_with_buffer_uri(inner, "link.bin", write_bin=None)
    with pytest.raises(SodError) as caught:
        load_gltf(path)
    assert caught.value.path.startswith("buffers[0]")


def test_a_file_uri_without_its_folder_is_refused():
    doc = copy.deepcopy(BASE_DOC)
    doc["buffers"] = [{"byteLength": len(BASE_BIN), "uri": "model.bin"}]
    with pytest.raises(SodError) as caught:
        from_gltf(json.dumps(doc).encode())
    assert caught.value.path.startswith("buffers[0]")


def test_a_missing_bin_file_is_a_sod_error(tmp_path):
    with pytest.raises(SodError) as caught:
        load_gltf(_gltf_with_buffer_uri(tmp_path, "nothing.bin", write_bin=None))
    assert caught.value.path.startswith("buffers[0]")


@pytest.mark.parametrize("uri", ["data:application/octet-stream;base64,@@@@",
                                 "data:application/octet-stream;base64",
                                 "data:application/octet-stream;base64,AAAA"])
def test_a_bad_or_short_data_uri_is_a_sod_error(uri):
    doc = copy.deepcopy(BASE_DOC)
    doc["buffers"] = [{"byteLength": len(BASE_BIN), "uri": uri}]
    with pytest.raises(SodError) as caught:
        from_gltf(json.dumps(doc).encode())
    assert caught.value.path.startswith("buffers[0]")


def test_an_image_folder_name_never_chooses_where_textures_are_written(tmp_path):
    """Image names that try to leave the folder give texture names without a folder part."""
    doc = copy.deepcopy(BASE_DOC)
    png = _png()
    binary = bytearray(BASE_BIN)
    binary.extend(png)
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(BASE_BIN), "byteLength": len(png)})
    doc["images"] = [{"bufferView": len(doc["bufferViews"]) - 1, "mimeType": "image/png", "name": "../../evil/x.tga"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    doc["materials"][0].pop("extras", None)
    result = from_gltf(join(doc, bytes(binary)))
    textures = {n.mesh.texture for n in result.sod.nodes if n.mesh is not None}
    assert all("/" not in t and "\\" not in t and ".." not in t for t in textures), textures


def _png() -> bytes:
    import io

    from PIL import Image

    out = io.BytesIO()
    Image.new("RGB", (4, 4), (1, 2, 3)).save(out, format="PNG")
    return out.getvalue()


def test_numbers_decode_to_the_same_model_whatever_the_layout():
    """Sanity of the cases above: the base file imports to the shuttle's nodes."""
    sod = from_gltf(_VALID).sod
    assert [n.name for n in sod.nodes] == [n.name for n in sodschema.load(SHUTTLE).nodes]
    assert np.isfinite(np.concatenate([n.mesh.vertices for n in sod.nodes if n.mesh is not None])).all()


# --------------------------------------------------------------------------------------------
# inputs that once exposed a defect of the import (tests/regressions/README.md says which)

REGRESSIONS = Path(__file__).resolve().parent / "regressions"
_GLTF_REGRESSIONS = sorted(p for p in REGRESSIONS.iterdir() if p.suffix.lower() in (".glb", ".gltf"))


def test_the_import_has_regression_inputs():
    assert _GLTF_REGRESSIONS


@pytest.mark.parametrize("path", _GLTF_REGRESSIONS, ids=lambda p: p.name)
def test_import_regression_inputs(path):
    """Each through the fuzzer's oracle (``fuzz/oracle.py``: a model or a SodError) and
    refused with a path, since each is broken."""
    import sys

    root = str(REPO)
    if root not in sys.path:
        sys.path.insert(0, root)
    from fuzz import oracle

    data = path.read_bytes()
    oracle.check_gltf(data)
    peak, error = _peak(data)
    assert error is not None and error.path, path.name
    assert peak < MEMORY_BOUND + 8 * len(data)


def test_a_mesh_node_whose_matrix_hint_is_flat_imports_with_its_node_s_transform():
    """Found by the glTF fuzz target (on an export of a real file, rebuilt here on the project's
    own shuttle): a mesh node whose exact-matrix hint has no volume (all axes zero) and no longer
    agrees with the node's transform. The check for glTF-Transform's quantize inverted that
    matrix: numpy's ``LinAlgError``. A flat hint is no quantize: the node's own transform wins."""
    def edit(doc):
        node = doc["nodes"][HULL]
        node.setdefault("extras", {})["sod_matrix"] = [0.0] * 9 + [1.0, 2.0, 3.0]
        node["translation"] = [5.0, 0.0, 0.0]

    data = _glb(edit)
    result = from_gltf(data)
    hull = next(n for n in result.sod.nodes if n.name == "m_hull")
    assert np.allclose(hull.local_transform[3], [-5.0, 0.0, 0.0])  # the node's translation, X mirrored back
    assert np.allclose(hull.local_transform[:3], np.eye(3))
    import sys

    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from fuzz import oracle

    oracle.check_gltf(data)


def test_a_sod_file_given_to_the_import_is_named_as_one(tmp_path, capsys):
    with pytest.raises(SodError, match=r"a SOD file, not glTF \(it starts with b'Storm3D_SW'\); SOD becomes glTF "
                                       r"with sod convert --to glb\|gltf"):
        from_gltf(SHUTTLE.read_bytes())
    from sodschema.cli import main

    ship = tmp_path / "Ship.SOD"
    ship.write_bytes(SHUTTLE.read_bytes())
    assert main(["convert", str(ship), "--to", "sod"]) == 2  # named by its suffix, before any output plan
    assert "Ship.SOD: --to sod imports glTF files (.glb, .gltf); a SOD file becomes glTF with --to glb|gltf" in (
        capsys.readouterr().err)
    disguised = tmp_path / "ship.glb"
    disguised.write_bytes(SHUTTLE.read_bytes())
    assert main(["convert", str(disguised), "--to", "sod", "--force"]) == 1  # by its bytes
    assert "a SOD file, not glTF" in capsys.readouterr().err
    assert ship.read_bytes() == SHUTTLE.read_bytes() == disguised.read_bytes()  # the models are untouched


_FEATURE_NOTES = {"skin": "posed by its skin", "morph": "morph targets applied", "colours": "COLOR_0",
                  "textured": "KHR_texture_transform applied", "quantised": "baked into the vertices",
                  "instanced": "instances of EXT_mesh_gpu_instancing", "names": "spelled 'Omega'"}
"""What the import notes on each feature seed of the glTF fuzz target (``fuzz/gltf_features.py``)."""


def test_the_fuzz_target_s_feature_seeds_reach_what_they_are_for():
    """The seeds the glTF fuzz target adds to our exports each reach the reading they stand for
    (a note of it, or for compressed geometry the vertices decoded from it) and pass the oracle."""
    import sys

    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from fuzz import oracle
    from fuzz.gltf_features import feature_files

    seen = set()
    for name, data in feature_files():
        feature = name.split(".")[0]
        seen.add(feature)
        oracle.check_gltf(data)
        result = from_gltf(data)
        if feature in ("draco", "meshopt"):
            doc = json.loads(data) if name.endswith(".gltf") else split(data)[0]
            extension = "KHR_draco_mesh_compression" if feature == "draco" else "EXT_meshopt_compression"
            assert extension in doc["extensionsRequired"]
            (vertices,) = [n.mesh.vertices for n in result.sod.nodes if n.mesh is not None]
            # the unit quad, X mirrored into the game's handedness: only the compressed data holds it
            assert np.asarray(vertices).tolist() == [[0, 0, 0], [-1, 0, 0], [-1, 1, 0], [0, 1, 0]], (name, vertices)
        elif feature != "all":
            assert any(_FEATURE_NOTES[feature] in note for note in result.notes), (name, result.notes)
    assert seen == {*_FEATURE_NOTES, "draco", "meshopt", "all"}
