"""Stage 5 of the import, the materials: what each glTF material gives a SOD mesh (its
texture, texture material, cull type; read once, when a primitive first names it) and the
lighting materials of the file: the contract's while they agree with the glTF materials, else
made from them (base colour, roughness, ``KHR_materials_unlit``, the emissive colour)."""

from __future__ import annotations

import copy
import math
from typing import Any, cast

import numpy as np

from ...format.model import LightingMaterial, LightingModel
from ...semantics.scene import lighting_byte, lighting_model
from ..contract import UNLIT, Key, agrees, base_colour, model_byte, roughness, texture_material_of
from ..document import fail
from .names import specific
from .state import ImportState, Material
from .textures import texture_name
from .readers import SUFFIX, hint_f32s, hint_number, hint_text, hint_u8, extras_of, sod_name
from ...base.outputs import safe_name
from .readers import stem

EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"
TEXTURE_TRANSFORM = "KHR_texture_transform"
DEFAULT_LIGHTING = "default"
"""The lighting material of a primitive without a material (glTF's default: white, rough)."""
AGREES = 1e-5
"""How near a lighting material's exported value must stay to count as unchanged: Blender
keeps colours and roughness in float32 and writes them back rounded (about 1e-7 relative)."""


def read(st: ImportState) -> None:
    """The file's lighting materials."""
    st.lighting_materials = lighting_materials(st)


def material_of(st: ImportState, prim: dict, where: str) -> Material:
    """What one primitive's material gives a SOD mesh and group (read once per material)."""
    r = st.doc
    if "material" not in prim:
        lighting = "" if st.contract is not None else DEFAULT_LIGHTING
        made = Material(lighting=lighting, colour=np.ones(4))
        if lighting:
            st.used_lighting.setdefault(lighting, made)
        return made
    i = r.index(prim, "material", "materials", where + ".material")
    if i in st.materials:
        return st.materials[i]
    mat = r.item("materials", i)
    mw = f"materials[{i}]"
    extras = extras_of(mat)
    name = specific(st, r.get(mat, "name", str, mw + ".name", None), "material", i)
    pbr = r.get(mat, "pbrMetallicRoughness", dict, mw + ".pbrMetallicRoughness", {})
    colour = r.numbers(pbr, "baseColorFactor", 4, mw + ".pbrMetallicRoughness.baseColorFactor",
                       np.ones(4))
    rough = r.get(pbr, "roughnessFactor", float, mw + ".pbrMetallicRoughness.roughnessFactor", 1.0)
    mode = r.get(mat, "alphaMode", str, mw + ".alphaMode", "OPAQUE")
    if mode not in ("OPAQUE", "MASK", "BLEND"):
        raise fail(mw + ".alphaMode", f"{mode!r} is not OPAQUE, MASK or BLEND")
    double = r.get(mat, "doubleSided", bool, mw + ".doubleSided", False)
    extensions = r.get(mat, "extensions", dict, mw + ".extensions", {}) or {}
    unlit = UNLIT in extensions
    info_path = mw + ".pbrMetallicRoughness.baseColorTexture"
    info = pbr.get("baseColorTexture")
    texture = texture_name(st, info, info_path)
    texcoord, uv_transform = texture_coordinates(st, info, info_path)
    bump = texture_name(st, mat.get("normalTexture"), mw + ".normalTexture", bump=True)
    hinted_texture = hint_text(extras.get(Key.TEXTURE))
    if hinted_texture is not None and (not texture or safe_name(stem(hinted_texture)).lower() == texture.lower()):
        texture = hinted_texture
    hinted_bump = hint_text(extras.get(Key.BUMP_TEXTURE))
    if hinted_bump and (not bump or safe_name(stem(hinted_bump)).lower() == bump.lower()):
        bump = hinted_bump
    lighting = sod_name(lighting_name(st, name, extras), mw + ".name", st.notes, "lighting material name")
    texture = sod_name(texture, info_path, st.notes, "texture name")
    emissive = r.numbers(mat, "emissiveFactor", 3, mw + ".emissiveFactor", np.zeros(3))
    if EMISSIVE_STRENGTH in extensions:
        strength = r.get(extensions[EMISSIVE_STRENGTH], "emissiveStrength", float,
                         f"{mw}.extensions.{EMISSIVE_STRENGTH}.emissiveStrength", 1.0)
        emissive = emissive * strength
    made = Material(lighting=lighting, texture=texture, texture_material=texture_material_of(mode), alpha_mode=mode,
                    double=double, bump=bump or "", gltf=i, unlit=unlit, colour=colour, roughness=rough,
                    extras=extras, emissive=np.minimum(emissive, 1.0) if np.any(emissive > 0) else None,
                    texcoord=texcoord, uv_transform=uv_transform)
    st.materials[i] = made
    st.used_lighting.setdefault(lighting, made)
    return made


def texture_coordinates(st: ImportState, info: Any, where: str) -> tuple[int, np.ndarray | None]:
    """The ``TEXCOORD_n`` set a texture reads and its ``KHR_texture_transform`` as a 3x3 matrix
    for UV columns (``offset`` times ``rotation`` times ``scale``, the extension's own order);
    ``(0, None)`` for no texture."""
    r = st.doc
    if not isinstance(info, dict):
        return 0, None
    texcoord = r.get(info, "texCoord", int, where + ".texCoord", 0)
    if texcoord < 0:
        raise fail(where + ".texCoord", f"{texcoord}: a texture coordinate set is not negative")
    extensions = r.get(info, "extensions", dict, where + ".extensions", {}) or {}
    if TEXTURE_TRANSFORM not in extensions:
        return texcoord, None
    tw = f"{where}.extensions.{TEXTURE_TRANSFORM}"
    ext = r.get(extensions, TEXTURE_TRANSFORM, dict, tw)
    offset = r.numbers(ext, "offset", 2, tw + ".offset", np.zeros(2))
    turn = r.get(ext, "rotation", float, tw + ".rotation", 0.0)
    scale = r.numbers(ext, "scale", 2, tw + ".scale", np.ones(2))
    texcoord = r.get(ext, "texCoord", int, tw + ".texCoord", texcoord)
    c, s = math.cos(turn), math.sin(turn)
    translation = np.array([[1, 0, offset[0]], [0, 1, offset[1]], [0, 0, 1]])
    rotation = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    scaling = np.diag([scale[0], scale[1], 1.0])
    matrix = translation @ rotation @ scaling
    if np.allclose(matrix, np.eye(3), atol=0):
        return texcoord, None
    st.notes.append(f"{where}: {TEXTURE_TRANSFORM} applied to the texture coordinates")
    return texcoord, matrix


def lighting_name(st: ImportState, name: str, extras: dict) -> str:
    if st.contract is not None and name == "default" and Key.LIGHTING_MATERIAL not in extras \
            and not extras.get(Key.LIGHTING_MATERIAL_MISSING):
        return ""  # the export names a group without a lighting material "default"
    m = SUFFIX.match(name)
    ours = st.contract is not None and (Key.LIGHTING_MATERIAL in extras or Key.TEXTURE_MATERIAL in extras
                                          or extras.get(Key.LIGHTING_MATERIAL_MISSING))
    if m and (m.group(1) in st.listed_lighting or ours):  # a tool's .NNN on a name several materials share
        return m.group(1)
    return name


def lighting_materials(st: ImportState) -> list[LightingMaterial]:
    out: list[LightingMaterial] = []
    listed = st.hints.get(Key.LIGHTING_MATERIALS)
    done: dict[str, tuple[LightingMaterial, LightingMaterial]] = {}  # name -> (as listed, as taken)
    version, contract = st.source_version, st.contract or 0
    if isinstance(listed, list):
        for k, entry in enumerate(listed):
            lm = lighting_from(entry, entry.get("name") if isinstance(entry, dict) else None, version, contract)
            if lm is None:
                st.notes.append(f"lighting material {k} of the extras is not readable: skipped")
                continue
            used = st.used_lighting.get(lm.name)
            first = done.get(lm.name)
            if first is not None and first[0] is not first[1] and lm == first[0]:
                taken = first[1]  # a copy of an edited material (1.2 lists one per mesh): edited alike
                lm = copy.deepcopy(taken)  # a record of its own, every field as the schema has it
            elif used is not None and first is None and not lighting_agrees(lm, used, version):
                edited = lighting_edited(lm, used, version)
                st.notes.append(f"lighting material {lm.name!r}: edited in the glTF; taken from its material")
                done[lm.name] = (lm, edited)
                lm = edited
            done.setdefault(lm.name, (lm, lm))
            out.append(lm)
    for name, used in st.used_lighting.items():
        if name in done or name == "":
            continue
        hinted = lighting_from(used.extras.get(Key.LIGHTING_MATERIAL), name, version, contract)
        if hinted is not None and lighting_agrees(hinted, used, version):
            lm = hinted
        else:
            lm = lighting_edited(LightingMaterial(name=name), used, version, fresh=True)
            if used.emissive is not None:
                st.notes.append(emissive_note(lm, used, version))
        out.append(lm)
        done[name] = (lm, lm)
    return out


def emissive_note(lm: LightingMaterial, used: Material, version: str) -> str:
    """What became of a material's emissive colour (see :func:`lighting_edited`)."""
    glow = "#{:02x}{:02x}{:02x}".format(*(int(round(float(c) * 255)) for c in np.asarray(used.emissive)))
    if lighting_model(lm, version) == LightingModel.CONSTANT and not used.unlit:
        return (f"lighting material {lm.name!r}: emissive {glow} at least as bright as its base colour: "
                "the constant (unlit) model, with the brighter of the two as its colour")
    return (f"lighting material {lm.name!r}: emissive {glow} dimmer than its base colour: lit as usual "
            "(the game's lighting materials have no emission)")


def lighting_from(entry: Any, name: Any, version: str, contract: int) -> LightingMaterial | None:
    """A lighting material of the extras (its ``lighting_model`` as the contract writes it:
    :func:`~sodschema.gltf.contract.model_byte`), or ``None`` where a value is not readable."""
    if not isinstance(entry, dict) or hint_text(name) is None:
        return None
    colours = [hint_f32s(entry.get(k), 3) for k in ("ambient", "diffuse", "specular")]
    power = hint_number(entry.get("specular_power"))
    model = model_byte(entry.get("lighting_model"), version, contract)
    extra = entry.get("extra")
    if any(c is None for c in colours) or power is None or model is None:
        return None
    if extra is not None and hint_u8(extra) is None:
        return None
    ambient, diffuse, specular = (cast(np.ndarray, c) for c in colours)  # none is None (checked above)
    return LightingMaterial(name=name, ambient=ambient, diffuse=diffuse, specular=specular,
                            specular_power=np.float32(power), lighting_model=model,
                            extra=None if extra is None else hint_u8(extra))


def lighting_agrees(lm: LightingMaterial, used: Material, version: str) -> bool:
    """Whether exporting ``lm`` (of a file of ``version``) gives the glTF material ``used`` stands for."""
    model = lighting_model(lm, version)
    colour = used.colour if used.colour is not None else np.ones(4)
    if model == LightingModel.CONSTANT and used.unlit:  # unlit: the roughness says nothing (Blender writes 0.9)
        return agrees(base_colour(lm.diffuse)[:3], colour[:3], AGREES)
    return (agrees(base_colour(lm.diffuse)[:3], colour[:3], AGREES)
            and agrees(roughness(model, lm.specular_power), used.roughness, AGREES)
            and (model == LightingModel.CONSTANT) == used.unlit)


def lighting_edited(lm: LightingMaterial, used: Material, version: str, fresh: bool = False) -> LightingMaterial:
    """``lm`` with what the glTF material says: diffuse from the base colour, the model from
    unlit / roughness (a roughness below 1 is phong with the exponent that gives it); a model
    that changes is stored as ``version`` stores it (:func:`~sodschema.semantics.scene.lighting_byte`).
    A new material (``fresh``) whose emissive colour is at least as bright as its base colour
    glows: the constant model, lit by the brighter of the two."""
    colour = used.colour if used.colour is not None else np.ones(4)
    diffuse = np.asarray(colour[:3], "<f4")
    was = lighting_model(lm, version)
    model = was
    power = lm.specular_power
    glows = fresh and used.emissive is not None and float(np.max(used.emissive)) >= float(np.max(colour[:3]))
    if used.unlit or glows:
        model = LightingModel.CONSTANT
        if glows:
            diffuse = np.maximum(diffuse, np.asarray(used.emissive, "<f4"))
    elif fresh or not agrees(roughness(was, lm.specular_power), used.roughness, AGREES):
        rough = float(used.roughness)
        if 0 < rough < 1:
            model, power = LightingModel.PHONG, np.float32(2.0 / (rough * rough) - 2.0)
        elif model in (LightingModel.CONSTANT, LightingModel.PHONG) or fresh:
            model = LightingModel.LAMBERT
    elif model == LightingModel.CONSTANT:
        model = LightingModel.LAMBERT
    stored: Any = lm.lighting_model if model is None or (model == was and not fresh) else lighting_byte(model, version)
    return LightingMaterial(name=lm.name, ambient=lm.ambient if not fresh else diffuse.copy(), diffuse=diffuse,
                            specular=lm.specular, specular_power=power, lighting_model=stored, extra=lm.extra)
