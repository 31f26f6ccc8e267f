"""Every record works from a fresh interpreter, whatever was imported first.

The record classes must find their schema without help from another import (a record once
learnt it only when something else had imported the schema). Each test here starts a new
Python, imports one way a user would, and only then makes every public record class, for
every version: construction, coercion on assignment, defaults, build and sizeof. The checks
run in few interpreters (one per way of importing), so the suite stays fast.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parent.parent

RECORD_CLASSES = ("LegacyEntry", "LightingMaterial", "Texture", "VertexLightingGroup", "Polygon", "Mesh", "Node",
                  "AnimationChannel", "AnimationReference", "Sod")
"""Every public record class (tests/test_fresh.py checks this is the model's whole list)."""

FIRST_IMPORTS = {
    "package": f"from sodschema import {', '.join(RECORD_CLASSES)}, NodeType",
    "model": f"from sodschema.format.model import {', '.join(RECORD_CLASSES)}, NodeType",
    "attribute": "import sodschema\n" + "\n".join(f"{n} = sodschema.{n}" for n in (*RECORD_CLASSES, "NodeType")),
}
"""The ways a user starts: the package's names, the model module, attributes of the package."""

CHECKS = textwrap.dedent('''
    import json
    import sys

    import numpy as np

    report = {"made": [], "coerced": [], "versions": {}}
    required = {"LegacyEntry": {"first": "tex"}, "LightingMaterial": {"name": "mat"}, "Texture": {"name": "tex"},
                "Node": {"name": "root"}, "AnimationChannel": {"node": "root"},
                "AnimationReference": {"node": "root", "anim": "flip"}}

    # construction and coercion, before anything but the model is imported
    for cls in (LegacyEntry, LightingMaterial, Texture, VertexLightingGroup, Polygon, Mesh, Node, AnimationChannel,
                AnimationReference, Sod):
        record = cls(**required.get(cls.__name__, {}))
        for name, value in vars(record).items():
            assert repr(value) != "DEFAULT", (cls.__name__, name)
            if isinstance(value, np.ndarray):
                setattr(record, name, value.tolist())       # a nested list becomes the field's array again
                again = getattr(record, name)
                assert isinstance(again, np.ndarray) and again.dtype == value.dtype, (cls.__name__, name, again)
                assert again.shape == value.shape and again.tobytes() == value.tobytes(), (cls.__name__, name)
                report["coerced"].append(f"{cls.__name__}.{name}")
            elif isinstance(value, np.float32):
                setattr(record, name, 2)                    # a number becomes a FLOAT
                assert type(getattr(record, name)) is np.float32, (cls.__name__, name)
                report["coerced"].append(f"{cls.__name__}.{name}")
        report["made"].append(cls.__name__)

    # every version: one of each record the version holds, defaults, build, sizeof
    import sodschema
    from sodschema.format.schema import LEGACY_ENTRY, MESH, NODE, SOD
    from sodschema.format.walk import fields_of, resolve

    def has(record, name, version):
        field = next(f for f in fields_of(resolve(record, version)) if f.name == name)
        return not any(c is False for c in field.conditions)

    for version in sodschema.SUPPORTED:
        mesh = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "texcoords": [[0, 0], [1, 0], [0, 1]]}
        if has(MESH, "textures", version):
            mesh["textures"] = [Texture(name="tex")]
        if has(MESH, "vertex_lighting_groups", version):
            mesh["vertex_lighting_groups"] = [VertexLightingGroup(lighting_material="mat",
                                                                  faces=[[[0, 0], [1, 1], [2, 2]]])]
        if has(MESH, "polygons", version):
            mesh["polygons"] = [Polygon()]
        hull = {"node_type": NodeType.MESH, "name": "hull", "parent": "root"}
        sod_fields = {"version": version, "lighting_materials": [LightingMaterial(name="mat")]}
        if has(NODE, "mesh", version):
            hull["mesh"] = Mesh(**mesh)
        else:
            sod_fields["meshes"] = [Mesh(name="hull", **mesh)]
            hull["mesh_name"] = "hull"
        if has(SOD, "legacy_table", version):
            sod_fields["legacy_table"] = [LegacyEntry(first="tex")]
        if has(SOD, "animation_channels", version):
            sod_fields["animation_channels"] = [AnimationChannel(node="hull")]
        if has(SOD, "animation_references", version):
            sod_fields["animation_references"] = [AnimationReference(node="hull", anim="flip")]
        sod = Sod(nodes=[Node(name="root"), Node(**hull)], **sod_fields)
        held = []

        def walk(record):
            held.append(type(record).__name__)
            for name, value in vars(record).items():
                if name.startswith("_"):
                    continue
                assert repr(value) != "DEFAULT", (version, type(record).__name__, name)
                for item in value if isinstance(value, list) else [value]:
                    if hasattr(type(item), "__schema__"):
                        walk(item)

        walk(sod)
        data = sodschema.build(sod)
        assert sodschema.sizeof(sod) == len(data), version
        back = sodschema.parse(data)
        assert back == sod, version
        assert back.version == version and len(back.nodes) == 2
        report["versions"][version] = sorted(set(held))
    print(json.dumps(report))
''')


def _run(first_import: str) -> dict:
    program = first_import + "\n" + CHECKS
    done = subprocess.run([sys.executable, "-c", program], cwd=TOP, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("way", sorted(FIRST_IMPORTS))
def test_every_record_works_in_a_fresh_interpreter_in_every_version(way):
    import sodschema

    report = _run(FIRST_IMPORTS[way])
    assert report["made"] == list(RECORD_CLASSES)
    # a field of each kind was assigned and came back as the format's type
    assert {"Node.local_transform", "LightingMaterial.diffuse", "LightingMaterial.specular_power",
            "AnimationChannel.period", "Mesh.vertices"} <= set(report["coerced"])
    assert list(report["versions"]) == list(sodschema.SUPPORTED)
    every = set().union(*map(set, report["versions"].values()))
    assert every == set(RECORD_CLASSES)  # each class was built in some version


def test_the_list_of_record_classes_is_the_models():
    from sodschema.format import model
    from sodschema.format.records import Model

    classes = {name for name in model.__all__ if isinstance(getattr(model, name), type)
               and issubclass(getattr(model, name), Model)}
    assert classes == set(RECORD_CLASSES)


def test_a_record_class_is_never_without_its_schema():
    """Each class is made in the module of its record, so the module that gives it gives its
    schema: the dependency is the import, not a side effect of another."""
    from sodschema.format import model, schema

    for name in RECORD_CLASSES:
        cls = getattr(model, name)
        assert cls.__module__ == schema.__name__
        assert cls.__schema__.cls is cls
