"""glTF written by other tools: what pipelines do to our exports still imports as the same model.

``@gltf-transform/cli`` (pinned in ``.ci/run``) rewrites our exports the way pipelines do:
``quantize`` (KHR_mesh_quantization: normalised integer attributes, and node transforms or new
child nodes that undo them), ``unweld``, ``reorder`` and ``dedup``. The layouts it does not
write are written here by hand from our exports: interleaved buffer views, sparse accessors,
``data:`` URIs, and a file stripped of every extra and ``_SOD_`` attribute (a file of a tool
that knows nothing of SOD). Its ``draco`` and ``meshopt`` compress the geometry, which the
import decodes (DracoPy, meshoptimizer); a file that requires an extension the import does
not read is refused with an error that names it.

"The same model" is :func:`same_model.differences`: nodes, world positions, triangles,
lighting materials, textures, version.
"""

from __future__ import annotations

import base64
import copy
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import corpus_files
from conftest import missing_tool as _missing
from conftest import node_tools
from glb import COMPONENTS, join, read_accessor, split
from same_model import differences, summarise

import sodschema

pytest.importorskip("pygltflib")

from sodschema.base.errors import SodError  # noqa: E402
from sodschema.gltf import from_gltf, load_gltf, save_gltf, to_gltf  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _gltf_transform() -> Path:
    """The glTF-Transform command: under ``GLTF_VALIDATOR_NODE_MODULES`` where set, else of
    the node tools this test session installs."""
    given = os.environ.get("GLTF_VALIDATOR_NODE_MODULES")
    return (Path(given) if given else node_tools()) / ".bin" / "gltf-transform"
CRUISER = REPO / "examples" / "cruiser.sod"

PIPELINE_FILES = ("armada1/Fbattle.sod", "armada1/Kbase.SOD", "fleetops/fed_intrepidT.SOD")
"""Corpus files rewritten by glTF-Transform (besides the project's own cruiser): a large
hierarchy with sprites, emitters and animation (exported with its textures), a 1.6 station,
a 1.93 ship."""
COMMANDS = ("quantize", "unweld", "reorder", "dedup")
QUANTISED = 1 / (2 ** 14 - 1)
"""glTF-Transform's default position quantisation: 14 bits over each mesh's extent."""




def _inputs() -> list:
    params = [pytest.param("cruiser", id="cruiser")]
    corpus = {p.values[0].name: p for p in corpus_files() if p.values[0] is not None}
    params += [pytest.param(name, id=name) for name in PIPELINE_FILES if name in corpus]
    return params


def _original(name: str) -> sodschema.Sod:
    if name == "cruiser":
        return sodschema.load(CRUISER)
    root = os.environ.get("SOD_CORPUS")
    if not root:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    return sodschema.load(Path(root) / name)


def _textures(name: str) -> Path | None:
    root = os.environ.get("SOD_CORPUS")
    return Path(root) / "textures" / "armada1" if root and name == "armada1/Fbattle.sod" else None


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    """Every input exported by us and rewritten by each command: ``{(name, command): path}``."""
    gltf_transform = _gltf_transform()
    if not gltf_transform.exists():
        _missing(f"{gltf_transform} is missing")
    root = tmp_path_factory.mktemp("gltf_transform")
    out = {}
    for param in _inputs():
        name = param.values[0]
        if name != "cruiser" and not os.environ.get("SOD_CORPUS"):
            continue
        ours = root / (name.replace("/", "__") + ".glb")
        save_gltf(_original(name), ours, textures=_textures(name))
        out[(name, "ours")] = ours
        for command in COMMANDS + (("draco", "meshopt") if name == "cruiser" else ()):
            target = ours.with_suffix(f".{command}.glb")
            proc = subprocess.run([str(gltf_transform), command, str(ours), str(target)],
                                  capture_output=True, text=True, timeout=300)
            assert proc.returncode == 0, f"gltf-transform {command} {name}: {proc.stdout}{proc.stderr}"
            out[(name, command)] = target
    return out


def _extent_tolerance(sod: sodschema.Sod) -> float:
    """The quantisation error as a fraction of the model's size: half a step of the largest
    mesh's extent, plus float32 rounding of the node transforms that undo it."""
    s = summarise(sod)
    largest = max((np.ptp(t.reshape(-1, 3), axis=0).max() for t in s.triangles if len(t)), default=0.0)
    return max(1e-4, (0.5 * QUANTISED * largest) / s.size * 1.01 + 1e-6)


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("name", _inputs())
def test_gltf_transform_rewrite_imports_as_the_same_model(pipeline, name, command):
    original = _original(name)
    if (name, command) not in pipeline:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    back = load_gltf(pipeline[(name, command)]).sod
    sodschema.parse(sodschema.build(back))
    tolerance = _extent_tolerance(original) if command == "quantize" else 1e-4
    # dedup merges materials that differ only in name (and extras), so the faces of those
    # lighting materials come back under the name of the one it kept
    merged = command == "dedup"
    assert differences(original, back, tolerance=tolerance, by_material=not merged,
                       compare_materials=not merged) == []
    if merged:
        before = summarise(original).materials
        for lm_name, values in summarise(back).materials.items():
            assert lm_name in before and np.allclose(values, before[lm_name], atol=1e-6), lm_name
    a, b = summarise(original).bounds, summarise(back).bounds
    if a is not None:
        assert np.abs(a[0] - b[0]).max() <= tolerance * summarise(original).size
        assert np.abs(a[1] - b[1]).max() <= tolerance * summarise(original).size


def test_quantize_really_wrote_integer_attributes(pipeline):
    doc, _ = split(pipeline[("cruiser", "quantize")].read_bytes())
    assert "KHR_mesh_quantization" in doc["extensionsRequired"]
    positions = {doc["accessors"][p["attributes"]["POSITION"]]["componentType"]
                 for m in doc["meshes"] for p in m["primitives"]}
    assert positions <= {5120, 5121, 5122, 5123}


@pytest.mark.parametrize("command, extension", [("draco", "KHR_draco_mesh_compression"),
                                                ("meshopt", "EXT_meshopt_compression")])
def test_compressed_geometry_decodes_as_the_same_model(pipeline, command, extension):
    doc, _ = split(pipeline[("cruiser", command)].read_bytes())
    assert extension in doc["extensionsRequired"]  # the tool really compressed it
    original = _original("cruiser")
    back = load_gltf(pipeline[("cruiser", command)]).sod
    sodschema.parse(sodschema.build(back))
    # both quantise positions (14 bits over each mesh by default, as quantize does)
    assert differences(original, back, tolerance=_extent_tolerance(original)) == []


def test_a_required_extension_the_import_does_not_decode_is_refused():
    extension = "EXT_made_up_compression"
    doc, binary = split(to_gltf(sodschema.load(CRUISER), binary=True).files["model.glb"])
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {extension})
    doc["extensionsRequired"] = [extension]
    with pytest.raises(SodError) as caught:
        from_gltf(join(doc, binary))
    assert extension in str(caught.value) and caught.value.path.startswith("extensionsRequired")


def test_an_extension_only_used_is_ignored():
    doc, binary = split(to_gltf(sodschema.load(CRUISER), binary=True).files["model.glb"])
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"EXT_made_up"})
    assert differences(sodschema.load(CRUISER), from_gltf(join(doc, binary)).sod) == []


# --------------------------------------------------------------------------------------------
# layouts written by hand


def _interleave(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    """Every primitive's vertex attributes in one interleaved buffer view (byteStride padded to
    4 bytes), appended to the buffer; the old views stay, unused."""
    doc = copy.deepcopy(doc)
    out = bytearray(binary)
    done: dict[tuple, dict] = {}
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            key = tuple(sorted(prim["attributes"].items()))
            if key in done:
                prim["attributes"] = dict(done[key])
                continue
            names = sorted(prim["attributes"])
            arrays = [read_accessor(doc, binary, prim["attributes"][n]) for n in names]
            count = len(arrays[0])
            offsets, stride = [], 0
            for a in arrays:
                offsets.append(stride)
                stride += a.dtype.itemsize * a.shape[1]
                stride += -stride % 4
            block = np.zeros((count, stride), dtype=np.uint8)
            for a, at in zip(arrays, offsets):
                raw = np.ascontiguousarray(a).view(np.uint8).reshape(count, -1)
                block[:, at:at + raw.shape[1]] = raw
            out.extend(b"\0" * (-len(out) % 4))
            doc["bufferViews"].append({"buffer": 0, "byteOffset": len(out), "byteLength": block.size,
                                       "byteStride": stride, "target": 34962})
            out.extend(block.tobytes())
            view = len(doc["bufferViews"]) - 1
            for n, at in zip(names, offsets):
                accessor = dict(doc["accessors"][prim["attributes"][n]], bufferView=view, byteOffset=at)
                doc["accessors"].append(accessor)
                prim["attributes"][n] = len(doc["accessors"]) - 1
            done[key] = dict(prim["attributes"])
    return doc, bytes(out)


def _sparse(doc: dict, binary: bytes, *, with_base: bool) -> tuple[dict, bytes]:
    """Every POSITION accessor made sparse: without a base (zeros, every non-zero vertex
    substituted) or over a base view whose every third vertex is wrong and substituted."""
    doc = copy.deepcopy(doc)
    out = bytearray(binary)

    def append(payload: bytes) -> int:
        out.extend(b"\0" * (-len(out) % 4))
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(out), "byteLength": len(payload)})
        out.extend(payload)
        return len(doc["bufferViews"]) - 1

    replaced: dict[int, int] = {}
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            index = prim["attributes"]["POSITION"]
            if index in replaced:
                prim["attributes"]["POSITION"] = replaced[index]
                continue
            values = read_accessor(doc, binary, index)
            accessor = {k: v for k, v in doc["accessors"][index].items() if k not in ("bufferView", "byteOffset")}
            if with_base:
                chosen = np.arange(0, len(values), 3)
                base = values.copy()
                base[chosen] += 1000.0
                accessor["bufferView"] = append(base.astype("<f4").tobytes())
            else:
                chosen = np.flatnonzero(np.any(values != 0, axis=1))
            if len(chosen) == 0:
                continue
            index_type = 5121 if chosen.max() < 256 else 5123 if chosen.max() < 65536 else 5125
            accessor["sparse"] = {
                "count": len(chosen),
                "indices": {"bufferView": append(chosen.astype(COMPONENTS[index_type]).tobytes()),
                            "componentType": index_type},
                "values": {"bufferView": append(values[chosen].astype("<f4").tobytes())},
            }
            doc["accessors"].append(accessor)
            replaced[index] = prim["attributes"]["POSITION"] = len(doc["accessors"]) - 1
    return doc, bytes(out)


def _stripped(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    """No extras anywhere and no ``_SOD_`` attributes: what a tool that knows nothing of SOD
    writes."""
    doc = copy.deepcopy(doc)

    def walk(value):
        if isinstance(value, dict):
            value.pop("extras", None)
            for v in value.values():
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)

    walk(doc)
    for mesh in doc.get("meshes", []):
        for prim in mesh["primitives"]:
            prim["attributes"] = {k: v for k, v in prim["attributes"].items() if not k.startswith("_")}
    return doc, binary


def _data_uri_gltf(doc: dict, binary: bytes, folder: Path) -> Path:
    doc = copy.deepcopy(doc)
    doc["buffers"] = [{"byteLength": len(binary),
                       "uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode()}]
    for image in doc.get("images", []):
        view = doc["bufferViews"][image.pop("bufferView")]
        payload = binary[view.get("byteOffset", 0):view.get("byteOffset", 0) + view["byteLength"]]
        image["uri"] = f"data:{image.get('mimeType', 'image/png')};base64," + base64.b64encode(payload).decode()
    path = folder / "model.gltf"
    path.write_text(json.dumps(doc))
    return path


def _hand_inputs() -> list:
    params = [pytest.param("cruiser", id="cruiser")]
    corpus = {p.values[0].name for p in corpus_files() if p.values[0] is not None}
    params += [pytest.param(n, id=n) for n in ("armada1/Fbattle.sod", "fleetops/fed_intrepidT.SOD") if n in corpus]
    return params


def _ours(name: str) -> tuple[sodschema.Sod, dict, bytes]:
    sod = _original(name)
    doc, binary = split(to_gltf(sod, binary=True, textures=_textures(name)).files["model.glb"])
    return sod, doc, binary


@pytest.mark.parametrize("name", _hand_inputs())
def test_interleaved_buffer_views_import_as_the_same_model(name):
    sod, doc, binary = _ours(name)
    doc, binary = _interleave(doc, binary)
    assert any("byteStride" in v for v in doc["bufferViews"])
    assert differences(sod, from_gltf(join(doc, binary)).sod, tolerance=1e-6) == []


@pytest.mark.parametrize("with_base", [False, True], ids=["no-base", "over-a-base"])
@pytest.mark.parametrize("name", _hand_inputs())
def test_sparse_accessors_import_as_the_same_model(name, with_base):
    sod, doc, binary = _ours(name)
    doc, binary = _sparse(doc, binary, with_base=with_base)
    assert any("sparse" in a for a in doc["accessors"])
    assert differences(sod, from_gltf(join(doc, binary)).sod, tolerance=1e-6) == []


@pytest.mark.parametrize("name", _hand_inputs())
def test_data_uris_import_as_the_same_model(name, tmp_path):
    sod, doc, binary = _ours(name)
    path = _data_uri_gltf(doc, binary, tmp_path)
    assert list(tmp_path.iterdir()) == [path]  # nothing but the .gltf itself
    result = load_gltf(path)
    assert differences(sod, result.sod, tolerance=1e-6) == []
    assert from_gltf(path.read_bytes()).sod == result.sod  # no folder needed for data: URIs


def test_a_gltf_of_another_tool_imports_its_geometry(tmp_path):
    """No extras and no vertex attributes of ours: names, hierarchy, world positions,
    triangles and the texture (from the image's name) still come back; the emitters are found
    by their ``e_`` prefix (which becomes part of no name)."""
    from PIL import Image

    Image.new("RGB", (8, 8), (90, 90, 100)).save(tmp_path / "cruiser.tga")
    sod = _original("cruiser")
    # one scene of every node (without its extras the game view's copies would be nodes too)
    doc, binary = split(to_gltf(sod, binary=True, textures=tmp_path, lod="all", overlays=True).files["model.glb"])
    doc, binary = _stripped(doc, binary)
    back = from_gltf(join(doc, binary), name="cruiser").sod  # the model's name, which its texture's begins with
    assert back.version == "1.8"
    expected = copy.deepcopy(sod)
    for node in expected.nodes:
        if node.node_type == sodschema.NodeType.EMITTER:
            assert node.name.startswith("e_")
            node.name = node.name[2:]
    assert differences(expected, back, tolerance=1e-6, types=False, compare_materials=False) == []
    emitters = [n.name for n in back.nodes if n.node_type == sodschema.NodeType.EMITTER]
    assert emitters == ["warp_port", "warp_starboard"]
