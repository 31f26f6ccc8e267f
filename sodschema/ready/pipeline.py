"""The whole run: a detailed model (glTF or SOD) to a mod folder laid out as the game's, then
checked as ``sod check`` checks a mod.

The folder (:func:`make_ready`)::

    MODDIR/SOD/NAME.sod            the model, of the game's version (Armada I 1.8, Armada II 1.93)
    MODDIR/Textures/RGB/NAME.tga   each texture, with its distant copies NAME.1 ...
    MODDIR/ODF/NAME.odf            with --like: the stock ship's ODF included, model and name overridden

Each stage is a function of its own module: :func:`load_model` (here), the levels
(:func:`sodschema.ready.levels.make_levels`), the textures (:func:`game_textures` here, with
:mod:`sodschema.ready.pictures`), the hardpoints (:mod:`sodschema.ready.hardpoints`), the
writing and :func:`check_folder`. :class:`Ready` holds what each made and the CPU time of each.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ..base.errors import SodError
from ..base.outputs import atomic_write, safe_name
from ..base.paths import PathLike
from ..base.words import count
from ..codec import build, load, parse
from ..format.model import Mesh, Sod
from ..game.modcheck import FileFacts, check, file_facts, load_resources, lod_findings, model_index, odf_findings
from ..game.odf import Places
from ..game.texturefiles import TextureFolder
from ..semantics.scene import diffuse_colour, texture_names
from ..semantics.checks import Finding
from .levels import Levels, make_levels
from .pictures import Picture, colour_picture, open_picture, planned_textures, resized, write_textures

__all__ = [
    "GAMES",
    "Game",
    "Ready",
    "check_folder",
    "game_textures",
    "load_model",
    "make_ready",
    "model_name",
]

GLTF_SUFFIXES = (".gltf", ".glb")


@dataclass(frozen=True)
class Game:
    """What one game takes, by default: the SOD version it reads, the triangles of a ship's
    most detailed level, its levels of detail and its largest texture."""

    title: str
    version: str
    triangles: int
    levels: int
    texture_size: int


GAMES: dict[str, Game] = {
    # measured on the stock files (issue 27's table): Armada I ships hold 2 or 3 levels, the most
    # detailed a median 503 and at most 1,250 triangles, textures at most 256; Armada II files
    # mostly hold no levels, a median 1,518 and 90% under 3,328 triangles, textures at most 512
    "armada1": Game("Star Trek: Armada", "1.8", 1000, 3, 256),
    "armada2": Game("Star Trek: Armada II", "1.93", 3000, 1, 512),
}
"""The games ``--game`` names."""

Progress = Callable[[str], None]


@dataclass
class Ready:
    """What :func:`make_ready` made."""

    folder: Path
    name: str
    sod: Sod
    sod_path: Path
    levels: Levels
    textures: list[Path] = field(default_factory=list)
    """Every texture file written, distant copies too."""
    odf_path: Path | None = None
    notes: list[str] = field(default_factory=list)
    cpu: dict[str, float] = field(default_factory=dict)
    """CPU seconds of each stage, in the order they ran."""
    builders: list[str] = field(default_factory=list)
    """With ``like``: the stock ODFs that build the stock ship (``buildItemN``)."""


def model_name(path: PathLike, name: str | None = None) -> str:
    """The mod's file name: ``name``, else the model file's stem, as one safe file name
    without spaces or dots (``My Ship.glb`` -> ``My_Ship``)."""
    raw = name if name is not None else Path(path).stem
    out = safe_name(raw.replace(" ", "_").replace(".", "_"), default="ship", max_length=32)
    if name is not None and out != name:
        raise SodError(f"--name {name!r}: not a plain file name (say {out!r})")
    return out


def load_model(path: PathLike, version: str, textures: Sequence[PathLike] = ()) -> tuple[Sod, dict[str, bytes], list[str]]:
    """The model at ``path`` (glTF or SOD) as a :class:`Sod` of ``version``, the encoded
    pictures of its textures by name (a glTF's own; a SOD's found in the ``textures``
    folders), and the notes of the import or conversion."""
    source = Path(path)
    if source.suffix.lower() in GLTF_SUFFIXES:
        from ..gltf import load_gltf

        result = load_gltf(source, version=version)
        return result.sod, dict(result.images), list(result.notes)
    sod = load(source)
    notes: list[str] = []
    if sod.version != version:
        from ..semantics.versionconv import convert_version, summarise_losses

        sod, dropped = convert_version(sod, version, lossy=True)
        notes.append(f"converted to SOD {version}" + (f", dropping {count(len(dropped), 'value')}: "
                                                      + "; ".join(summarise_losses(dropped)[:4]) if dropped else ""))
    images: dict[str, bytes] = {}
    if textures:
        folder = TextureFolder(list(textures))
        for mesh in _meshes(sod):
            for _, name in texture_names(mesh):
                found = folder.find(name)
                if found is not None and name not in images:
                    images[name] = found.read_bytes()
    return sod, images, notes


def _meshes(sod: Sod) -> list[Mesh]:
    return [node.mesh for node in sod.nodes if node.mesh is not None]


def game_textures(sod: Sod, images: dict[str, bytes], size: int) -> tuple[list[Picture], list[str]]:
    """A picture for every texture a mesh of ``sod`` names, at the game's size (a power of two
    at most ``size``): its own picture resized, or, where the model ships none (or one that
    does not read), a picture of the colour of the mesh's lighting material; the notes."""
    pictures: dict[str, Picture] = {}
    notes: list[str] = []
    for mesh in _meshes(sod):
        for _, name in texture_names(mesh):
            if name.lower() in pictures:
                continue
            data = images.get(name)
            picture = None
            if data is not None:
                try:
                    image, note = resized(open_picture(data), size)
                    picture = Picture(name, image, note)
                except Exception as exc:  # noqa: BLE001  (Pillow raises many kinds for a broken image)
                    notes.append(f"texture {name!r}: its picture does not read ({type(exc).__name__}); "
                                 "the material's colour is used")
            if picture is None:
                colour = diffuse_colour(sod, mesh)
                picture = Picture(name, colour_picture(colour),
                                  "the model ships no picture: a picture of its material's colour "
                                  f"({', '.join(f'{c:.3g}' for c in colour)})")
            pictures[name.lower()] = picture
            if picture.note:
                notes.append(f"texture {name!r}: {picture.note}")
    return list(pictures.values()), notes


def _safe_texture_names(sod: Sod) -> list[str]:
    """Texture names a file system cannot hold as ``NAME.tga`` renamed in the model (in place)."""
    notes = []
    for mesh in _meshes(sod):
        for _, name in texture_names(mesh):
            safe = safe_name(name)
            if safe == name:
                continue
            if mesh.texture == name:
                mesh.texture = safe
            if mesh.textures:
                for entry in mesh.textures:
                    if entry.name == name:
                        entry.name = safe
            if mesh.assimilation_texture == name:
                mesh.assimilation_texture = safe
            notes.append(f"texture {name!r} renamed {safe!r} (a file name)")
    return notes


def make_ready(model: PathLike, folder: PathLike, *, game: str = "armada1", triangles: int | None = None,
               levels: int | None = None, texture_size: int | None = None, name: str | None = None,
               textures: Sequence[PathLike] = (), like: PathLike | None = None, odf: Sequence[PathLike] = (),
               atlas: bool = False, progress: Progress | None = None, force: bool = False) -> Ready:
    """Make ``model`` game-ready in the mod folder ``folder``: the game's version, levels of
    detail within its budget (``triangles`` in the most detailed of ``levels``), its textures
    at most ``texture_size``, and with ``like`` (a stock SOD, its ODF read from the ``odf``
    places) the stock ship's hardpoints and an ODF including the stock one; with ``atlas``, the
    textures of a model of more than 4 baked into one (:mod:`sodschema.ready.atlas`). Every file is
    written whole (atomically) after all stages have run; a file already in the folder is
    replaced only with ``force`` (else nothing is written).

    Raises:
        SodError: an unknown game, a bad option value, a model that does not read, or files
            already in the folder (without ``force``).
    """
    if game not in GAMES:
        raise SodError(f"--game {game!r}: one of {', '.join(GAMES)}")
    rules = GAMES[game]
    budget = rules.triangles if triangles is None else triangles
    level_count = rules.levels if levels is None else levels
    limit = rules.texture_size if texture_size is None else texture_size
    if budget < 1 or level_count < 1 or limit < 1:
        raise SodError(f"--triangles {budget}, --levels {level_count}, --texture-size {limit}: each at least 1")
    say = progress or (lambda stage: None)
    cpu: dict[str, float] = {}

    def timed(stage: str, work: Callable[[], Any]) -> Any:
        say(stage)
        start = time.process_time()
        out = work()
        cpu[stage] = cpu.get(stage, 0.0) + time.process_time() - start
        return out

    stem = model_name(model, name)
    sod, images, notes = timed("read", lambda: load_model(model, rules.version, textures))
    made: Levels = timed("levels", lambda: make_levels(sod, budget=budget, levels=level_count))
    notes = [n for n in notes if "--texture-size" not in n]  # the import's advice; the textures stage resizes
    notes.extend([*made.summary, *made.notes])
    ready_sod = made.sod
    builders: list[str] = []
    odf_text: str | None = None
    if like is not None:
        from .hardpoints import like_stock

        placed = timed("hardpoints", lambda: like_stock(ready_sod, like, odf, stem))
        ready_sod, odf_text, builders = placed.sod, placed.odf, placed.builders
        notes.extend(placed.notes)
    if ready_sod is sod:
        ready_sod = copy.deepcopy(sod)
    notes.extend(_safe_texture_names(ready_sod))
    if atlas:
        from .atlas import pack_atlas

        ready_sod, images, atlas_notes = timed("atlas", lambda: pack_atlas(ready_sod, images, limit, stem))
        notes.extend(atlas_notes)
    pictures, texture_notes = timed("textures", lambda: game_textures(ready_sod, images, limit))
    notes.extend(texture_notes)
    data = timed("build", lambda: build(ready_sod))
    out = Path(folder)
    sod_path = out / "SOD" / f"{stem}.sod"

    odf_target = out / "ODF" / f"{stem}.odf" if odf_text is not None else None
    planned = [sod_path, *planned_textures(out / "Textures" / "RGB", pictures), *([odf_target] if odf_target else [])]
    there = [str(p) for p in planned if p.exists()]
    if there and not force:
        raise SodError(f"{count(len(there), 'file')} already in {out} (--force replaces them): "
                       + ", ".join(there[:4]) + (" ..." if len(there) > 4 else ""))

    def write() -> tuple[list[Path], Path | None]:
        sod_path.parent.mkdir(parents=True, exist_ok=True)
        written = write_textures(out / "Textures" / "RGB", pictures)
        atomic_write(sod_path, data)
        odf_path = None
        if odf_text is not None:
            odf_path = out / "ODF" / f"{stem}.odf"
            odf_path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(odf_path, odf_text.encode("latin-1"))
        return written, odf_path

    written, odf_path = timed("write", write)
    return Ready(out, stem, ready_sod, sod_path, made, written, odf_path, notes, cpu, builders)


def check_folder(ready: Ready, *, textures: Sequence[PathLike] = (), base: Sequence[PathLike] = (),
                 odf: Sequence[PathLike] = (), sprites: Sequence[PathLike] | None = None) -> dict[str, list[Finding]]:
    """``sod check`` over a mod folder :func:`make_ready` wrote: the model (validate's findings
    and the X7xx checks) against the mod's textures and then ``textures``, the mod's texture
    chains (X703 to X706), its lighting materials against the SOD files of ``base``, and its ODF
    against the model with the ``odf`` places (and ``base``'s) for what it includes. The
    findings by file (a path, or an ODF's source), in that order; the stock folders given get
    none of their own."""
    start = time.process_time()
    mod_textures = ready.folder / "Textures"
    resources = load_resources([mod_textures, *map(str, textures)], None if sprites is None else list(map(str, sprites)))
    facts: dict[Path, FileFacts] = {ready.sod_path: file_facts(parse(ready.sod_path.read_bytes()))}
    base_facts: dict[Path, FileFacts] = {}
    for place in base:
        for path in sorted(Path(place).rglob("*")) if Path(place).is_dir() else [Path(place)]:
            if path.suffix.lower() == ".sod" and path.is_file():
                try:
                    base_facts[path] = file_facts(parse(path.read_bytes()), validated=False)
                except SodError:
                    continue  # a base file that does not read is left out, as sod check does
    found: dict[str, list[Finding]] = {}
    chains = lod_findings(resources)
    for path, findings in chains.items():
        if mod_textures in path.parents:
            found[str(path)] = findings
    for path, findings in check(facts, resources, base_facts).items():
        found[str(path)] = findings
    if ready.odf_path is not None:
        places = Places([ready.odf_path.parent, *map(str, odf),
                         *[str(p) for p in base if Path(p).is_dir() or Path(p).suffix.lower() in (".zfs", ".odf")]])
        models = model_index(facts, base_facts)
        for source, findings in odf_findings(places, places.names([0]), models, resources.sprites).items():
            found[str(source)] = findings
    ready.cpu["check"] = ready.cpu.get("check", 0.0) + time.process_time() - start
    return found
