"""What Blender shows of the add-on: properties, panels, the two operators, the preferences.

The properties of a node, a mesh and a lighting material live on the object and the material
(``obj.sod``, ``material.sod``) and are edited in the panels; the export reads them. The ones
that only tie Blender's data to the file (place in the node list, fingerprints) are hidden.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)
from bpy_extras.io_utils import ExportHelper, ImportHelper

from sodschema.base.errors import SodError
from sodschema.base.outputs import atomic_write
from sodschema.codec import build, load
from sodschema.format.model import NodeType
from sodschema.format.schema import TEXTURE_MATERIALS
from sodschema.format.versions import supported
from sodschema.game.modcheck import check, file_facts, load_resources
from sodschema.semantics.checks import validate
from sodschema.blender.exporter import DEFAULT_VERSION, scene_to_sod
from sodschema.blender.importer import build_plan
from sodschema.blender.plan import plan_import

__all__ = ["CLASSES", "register", "unregister", "ADDON_PACKAGE"]

ADDON_PACKAGE = "sodschema.blender"
"""The module name Blender knows the add-on by (its preferences are filed under it): this
package, or the installed add-on that forwards to it (:func:`register` is told)."""

_HIDDEN = {"options": {"HIDDEN"}}


def _node_type_name(kind: int) -> str:
    try:
        return NodeType(kind).name.replace("_", " ").lower()
    except ValueError:
        return f"type {kind} (unknown)"


class SodNodeProperties(bpy.types.PropertyGroup):
    node_type: IntProperty(name="Node type", description="SOD node type: 0 null, 1 mesh, 3 sprite, 11 LOD control, "
                           "12 emitter (-1: from the object, a mesh or a null)", min=-1, max=0xFFFF, default=-1)
    name: StringProperty(name="SOD name", description="The node's name in the file (Blender may have had to change "
                         "the object's: 63 bytes at most, no two alike); renaming the object sets a new one")
    emitter: StringProperty(name="Emitter", description="The @emitter block of the .spr files an emitter node names")
    texture: StringProperty(name="Texture", description="Diffuse texture base name (no folder, no extension)")
    texture_material: StringProperty(name="Texture material", description="Rasteriser and blend mode: "
                                     + ", ".join(TEXTURE_MATERIALS))
    cull_type: IntProperty(name="Cull type", description="0: both sides drawn, 1: back faces hidden", min=0, max=255)
    index: IntProperty(default=-1, **_HIDDEN)
    file_id: StringProperty(**_HIDDEN)
    blender_name: StringProperty(**_HIDDEN)
    parent_was: IntProperty(default=-1, **_HIDDEN)
    basis_print: StringProperty(**_HIDDEN)
    pose: StringProperty(**_HIDDEN)
    mesh_print: StringProperty(**_HIDDEN)
    action_print: StringProperty(**_HIDDEN)
    channels: StringProperty(**_HIDDEN)


class SodMaterialProperties(bpy.types.PropertyGroup):
    name: StringProperty(name="SOD name", description="The lighting material's name in the file")
    ambient: FloatVectorProperty(name="Ambient", subtype="COLOR", size=3, default=(0.0, 0.0, 0.0), soft_min=0, soft_max=1)
    diffuse: FloatVectorProperty(name="Diffuse", subtype="COLOR", size=3, default=(1.0, 1.0, 1.0), soft_min=0, soft_max=1)
    specular: FloatVectorProperty(name="Specular", subtype="COLOR", size=3, default=(0.0, 0.0, 0.0), soft_min=0, soft_max=1)
    specular_power: FloatProperty(name="Specular power", default=0.0, soft_min=0.0, soft_max=128.0)
    lighting_model: IntProperty(name="Lighting model", description="The stored byte (see the SOD reference: old "
                                "versions store the model plus one); -1: the version's Lambert", min=-1, max=255, default=-1)
    extra: IntProperty(name="Extra flag", description="Armada II's unknown flag (possibly self-illumination)", min=0, max=255)
    index: IntProperty(default=-1, **_HIDDEN)
    file_id: StringProperty(**_HIDDEN)
    blender_name: StringProperty(**_HIDDEN)
    material_print: StringProperty(**_HIDDEN)


class SodSceneProperties(bpy.types.PropertyGroup):
    file_json: StringProperty(**_HIDDEN)
    file_id: StringProperty(**_HIDDEN)
    version: StringProperty(name="Imported version", **_HIDDEN)
    source: StringProperty(**_HIDDEN)
    collection: StringProperty(name="Collection", description="The collection the import made: objects made in "
                               "Blender are exported when they are in it or below an imported object")


class SodPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE
    textures: StringProperty(name="Texture folder", subtype="DIR_PATH",
                             description="Folder of the game's .tga textures, found by name without case")

    def draw(self, context: Any) -> None:
        self.layout.prop(self, "textures")


def _preferences(context: Any) -> Any:
    addon = context.preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon is not None else None


class _PropertiesTab:
    """A panel on the tab ``bl_context`` of the Properties editor, shown while the tab's data
    (``context.object``, ``context.material``) is there and :meth:`shows` it."""

    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = ""

    @classmethod
    def poll(cls, context: Any) -> bool:
        data = getattr(context, cls.bl_context, None)
        return data is not None and cls.shows(data)

    @staticmethod
    def shows(data: Any) -> bool:
        return True


class SOD_PT_node(_PropertiesTab, bpy.types.Panel):
    bl_label = "Storm3D SOD node"
    bl_context = "object"

    @staticmethod
    def shows(data: Any) -> bool:
        return data.type in ("MESH", "EMPTY")

    def draw(self, context: Any) -> None:
        p = context.object.sod
        layout = self.layout
        layout.prop(p, "name")
        row = layout.row()
        row.prop(p, "node_type")
        row.label(text=_node_type_name(p.node_type) if p.node_type >= 0 else "from the object")
        if p.node_type == NodeType.EMITTER:
            layout.prop(p, "emitter")
        if context.object.type == "MESH":
            layout.prop(p, "texture")
            layout.prop(p, "texture_material")
            layout.prop(p, "cull_type")


class SOD_PT_material(_PropertiesTab, bpy.types.Panel):
    bl_label = "Storm3D SOD lighting material"
    bl_context = "material"

    def draw(self, context: Any) -> None:
        p = context.material.sod
        for name in ("name", "ambient", "diffuse", "specular", "specular_power", "lighting_model", "extra"):
            self.layout.prop(p, name)


class IMPORT_SCENE_OT_sod(bpy.types.Operator, ImportHelper):
    """Import a Storm3D SOD model (Star Trek: Armada, Armada II)"""

    bl_idname = "import_scene.sod"
    bl_label = "Import SOD"
    bl_options = {"REGISTER", "UNDO", "PRESET"}
    filename_ext = ".sod"
    filter_glob: StringProperty(default="*.sod;*.SOD", options={"HIDDEN"})
    textures: StringProperty(name="Texture folder", subtype="DIR_PATH",
                             description="Folder of the game's .tga textures (empty: the add-on preference)")

    def execute(self, context: Any) -> set[str]:
        folder = self.textures
        if not folder:
            prefs = _preferences(context)
            folder = prefs.textures if prefs is not None else ""
        folder = bpy.path.abspath(folder) if folder else ""
        if folder and not os.path.isdir(folder):
            self.report({"WARNING"}, f"texture folder {folder} is not a folder: textures left out")
            folder = ""
        try:
            started = time.perf_counter()
            sod = load(self.filepath)
            render = context.scene.render
            plan = plan_import(sod, name=Path(self.filepath).stem, textures=folder or None,
                               fps=render.fps / render.fps_base)
            objects = build_plan(plan, sod, context, source=self.filepath)
        except (SodError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for note in plan.notes:
            self.report({"INFO"}, note)
        self.report({"INFO"}, f"{Path(self.filepath).name}: SOD {sod.version}, {len(objects)} nodes "
                              f"({time.perf_counter() - started:.2f} s)")
        return {"FINISHED"}


def _versions(self: Any, context: Any) -> list[tuple[str, str, str]]:
    return [("DEFAULT", "As imported", "The version the scene was imported from, else " + DEFAULT_VERSION)] + [
        (v, v, f"SOD {v}") for v in supported()]


class EXPORT_SCENE_OT_sod(bpy.types.Operator, ExportHelper):
    """Export the scene as a Storm3D SOD model; checked first, nothing written when it cannot be one"""

    bl_idname = "export_scene.sod"
    bl_label = "Export SOD"
    bl_options = {"REGISTER", "PRESET"}
    filename_ext = ".sod"
    filter_glob: StringProperty(default="*.sod;*.SOD", options={"HIDDEN"})
    version: EnumProperty(name="Version", items=_versions, description="SOD version to write")
    check_only: BoolProperty(name="Check only", default=False, description="Report the findings, write nothing")
    textures: StringProperty(name="Texture folder", subtype="DIR_PATH",
                             description="Folder of the game's .tga textures: the mod check looks up every texture "
                             "the meshes name there (empty: the add-on preference; neither: validate's checks only)")

    def execute(self, context: Any) -> set[str]:
        version = None if self.version in ("", "DEFAULT") else self.version
        try:
            sod, notes = scene_to_sod(context, version)
            data = build(sod)
        except SodError as exc:
            self.report({"ERROR"}, f"not written: {exc}")
            return {"CANCELLED"}
        for note in notes:
            self.report({"WARNING"}, note)
        folder = self.textures
        if not folder:
            prefs = _preferences(context)
            folder = prefs.textures if prefs is not None else ""
        folder = bpy.path.abspath(folder) if folder else ""
        if folder and os.path.isdir(folder):  # the mod check: validate's findings and the textures'
            target = Path(self.filepath)
            findings = check({target: file_facts(sod)}, load_resources(textures=[folder]))[target]
        else:
            findings = validate(sod)
        for f in findings:
            # an error finding is a warning to Blender: an ERROR report makes the operator fail
            level = "WARNING" if f.severity in ("error", "warning") else "INFO"
            self.report({level}, f"{f.code} {f.path}: {f.message}" if f.path else f"{f.code}: {f.message}")
        if self.check_only:
            return {"FINISHED"}
        try:
            atomic_write(self.filepath, data)
        except OSError as exc:
            self.report({"ERROR"}, f"not written: {exc}")
            return {"CANCELLED"}
        errors = sum(f.severity == "error" for f in findings)
        self.report({"INFO"}, f"{Path(self.filepath).name}: SOD {sod.version}, {len(sod.nodes)} nodes, "
                              f"{len(data):,} bytes; {len(findings)} findings, {errors} errors")
        return {"FINISHED"}


def _menu_import(self: Any, context: Any) -> None:
    self.layout.operator(IMPORT_SCENE_OT_sod.bl_idname, text="Storm3D SOD (.sod)")


def _menu_export(self: Any, context: Any) -> None:
    self.layout.operator(EXPORT_SCENE_OT_sod.bl_idname, text="Storm3D SOD (.sod)")


CLASSES = (SodNodeProperties, SodMaterialProperties, SodSceneProperties, SodPreferences, SOD_PT_node,
           SOD_PT_material, IMPORT_SCENE_OT_sod, EXPORT_SCENE_OT_sod)


def register(package: str = ADDON_PACKAGE) -> None:
    global ADDON_PACKAGE
    ADDON_PACKAGE = package
    SodPreferences.bl_idname = package
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.sod = PointerProperty(type=SodNodeProperties)
    bpy.types.Material.sod = PointerProperty(type=SodMaterialProperties)
    bpy.types.Scene.sod = PointerProperty(type=SodSceneProperties)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)


def unregister() -> None:
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    del bpy.types.Scene.sod
    del bpy.types.Material.sod
    del bpy.types.Object.sod
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
