"""Import glTF 2.0 (``.gltf`` with its resources, or ``.glb``) as a SOD model.

Reached as :func:`sodschema.gltf.from_gltf` / :func:`sodschema.gltf.load_gltf`. The glTF is read
by :class:`~sodschema.gltf.document.Document`, checked as it is read: every malformed input is a
:class:`GltfImportError` naming the JSON path
(``meshes[3].primitives[0].attributes.POSITION``). Resources come only from ``data:`` URIs,
the GLB's binary chunk and files in the glTF's own folder (no ``..``, no absolute path, no URL
scheme). Read: interleaved buffer views (``byteStride``), sparse accessors, normalised integer
attributes (``KHR_mesh_quantization``), ``matrix`` or TRS nodes, every node of every scene (a
node in several scenes once), except the scenes marked ``extras.sod_view`` (the export's game
view: copies of nodes another scene holds) when the file has another, and the copies
themselves (``extras.sod_view_of``) wherever a tool that merges scenes (Blender) put them.
Compressed geometry (``KHR_draco_mesh_compression``, ``EXT_meshopt_compression``) is decoded; a
file whose ``extensionsRequired`` names another extension this import does not read is refused
with its name.

The import is stages over one :class:`~.state.ImportState` (:data:`STAGES`): the document
(:mod:`sodschema.gltf.document`), :mod:`.hierarchy`, :mod:`.transforms`, :mod:`.meshes` (with
:mod:`.primitives`), :mod:`.materials`, :mod:`.textures`, :mod:`.animation`, :mod:`.tables`,
:mod:`.finish`.

Our own export comes back exactly. Geometry is read from the accessors and nodes; the
extras contract of :mod:`sodschema.gltf.contract` adds what glTF cannot hold, each value a
*checked hint* used only while it agrees with the glTF (so an edit made in another tool wins):
the SOD index behind each glTF vertex (attribute ``_SOD_INDEX``, checked against the
positions and texture coordinates), unused vertices, exact matrices and keys (checked against
the TRS), lighting-material values (checked against the base colour, roughness and unlit),
texture material (against ``alphaMode``), cull type (against ``doubleSided``), node order,
names, empty groups and channels, end indices, the legacy table and texture flags; for 1.0 and
1.2 polygons (against the triangles), the mesh list (against the glTF meshes' names), 16-FLOAT
transforms (against the TRS) and the tables (against the meshes).

The game's conventions, for files from any tool (no extras needed):

* Roles: ``extras.sod_type`` (``null``, ``mesh``, ``sprite``, ``emitter``, ``lod control``;
  the export's ``hardpoint``, ``damage point`` and ``lod`` are null nodes) comes first, and
  ``extras.sod_emitter`` names an emitter's ``@emitter`` block. Otherwise a node with a mesh is
  a mesh node and an empty a null node, except that ``s_NAME`` is a sprite node ``NAME`` and
  ``e_NAME`` an emitter node ``NAME`` whose block is ``NAME`` up to its first ``_``.
* Hierarchy: one root; several top nodes go under a new null node ``root``. Nodes come
  parents first (depth-first pre-order), siblings in glTF order. A Blender ``.NNN`` suffix is
  undone where ``extras.sod_name`` says the original had that name. In a file without the
  contract every node gets a name no other node has (:func:`.tables.unique_node_names`: the
  first holder keeps it, a repeat becomes ``NAME.1``, a sprite ``NAME_1``), parents and
  channels following, with one note; the names ``extras.sod_name`` gives are kept.
* Transforms: a SOD node matrix is a rotation and a position. In a file without the contract,
  scale, shear and mirroring are baked into the node's vertices and its children's positions,
  with the winding flipped under a mirror. The frame change is the inverse of the export's
  (X mirrored back). A file with the contract keeps its matrices (SOD files scale nodes).
* Meshes: each primitive is a vertex-lighting group of its material; primitives that need a
  different texture, texture material or cull type become sibling mesh nodes (``NAME_1`` ...).
  Strips and fans become triangles, non-indexed primitives indexed; points and lines are
  dropped with a note. Vertices are welded by exact position and texture coordinates by exact
  value, in two index spaces as real files have them (a face repeating a vertex once welded
  draws nothing: dropped, one note counting them); a primitive without texture coordinates
  gets (0, 0) at every corner. A skinned mesh is posed by its joints as the default scene shows
  it and the skin dropped with a note; morph targets are applied at their default weights;
  ``EXT_mesh_gpu_instancing`` copies are baked into the mesh; a mesh several nodes show is made
  once per node.
* Materials: the material name is the lighting material's name (``.NNN`` undone where the
  contract lists the name); diffuse comes from the base colour, a roughness below 1 makes a
  phong exponent, ``KHR_materials_unlit`` the constant model. ``alphaMode`` OPAQUE, MASK,
  BLEND give the texture material ``default``, ``alphathreshold``, ``alpha``; ``doubleSided``
  means no culling. The base-colour image's name (sanitised: no folder, no extension) is the
  texture name; its ``texCoord`` set and ``KHR_texture_transform`` give the texture
  coordinates. An emissive colour at least as bright as the base colour is the constant model;
  vertex colours become the diffuse colour of a lighting material of their own (a note says
  so); a primitive without a material gets the lighting material ``default``. For 1.93 a
  normal texture, or ``extras.sod_bump_texture``, is the bump entry (and its image is kept only
  there).
* Names (:mod:`.names`): a name latin-1 cannot hold is transliterated with a note; in a file
  without the contract, generic or missing names of images, materials and nodes are made
  specific to the model (``MODEL_Image_0``), and every texture name begins with the model's
  name (its file's stem, or its folder's for a ``scene.*``: :func:`model_name`).
* Animation: TRS animations of a node become a matrix channel sampled evenly over their
  duration (a closing key equal to the first is the loop's end); weight animations are dropped
  with a note. Of several animations of a file without the contract one is taken, the first or
  the one asked for (:func:`.animation.chosen`), with a note listing the others.
* Versions 1.0 and 1.2 (the contract's version): a mesh's triangles become its polygons again
  where they are still the fans of the polygons the contract records (``sod_polygons``), else
  3-corner polygons; a mesh lights all its faces with one material, so primitives of several
  lighting materials are sibling mesh nodes. The texture table and lighting materials of 1.2
  are the contract's while they go with the meshes in post-order, else derived from them
  (:func:`~sodschema.format.meshtables.derived_tables`). In 1.0 the meshes form a list that nodes name
  (``sod_meshes``, ``sod_mesh_name``): nodes showing one glTF mesh name one mesh of it, a
  glTF mesh no node shows is a mesh no node names, a new mesh a new entry named after its
  node; a transform is its MATRIX34 with a fourth column ``0 0 0 1`` unless the contract's
  16 FLOATs still agree with the node.
* Limits: a group over 65,535 vertices, texture coordinates or faces is split into sibling
  mesh nodes with a note naming the count that overflowed; more than 65,535 nodes is an error.

What other tools do to our exports, undone where the contract shows it: Blender writes an
animated node's first key as its transform (the exact matrix is still taken beside it) and
renames duplicate names ``.NNN``, writes a roughness of 0.9 for an unlit material and sorts
animations and meshes by name (the contract's channels and mesh list are found by the node
and the name); glTF-Transform's ``quantize`` puts a mesh's dequantisation
into its node, or moves the mesh into an unnamed child (the node keeps its exact matrix and the
vertices take the difference). :func:`save_textures` writes the images as the game's ``.tga``
files with their half-size copies (``size``: halved to fit; never over a different picture
unless ``force``).

Version: ``version`` if given, else the one the contract records (on the root node, which
Blender keeps, or in ``asset.extras``), else 1.8.
"""

from __future__ import annotations

from pathlib import Path

from ...base.paths import PathLike
from ...format.versions import supported
from ..document import Document, GltfImportError
from . import animation, finish, hierarchy, materials, meshes, tables, textures, transforms
from .state import GltfImport, ImportState
from .textures import save_textures

__all__ = ["GltfImport", "GltfImportError", "from_gltf", "load_gltf", "model_name", "save_textures", "STAGES"]

STAGES = (hierarchy.read, transforms.read, meshes.read, materials.read, textures.read, animation.read,
          tables.read)
"""The stages after reading the document, in order, each filling its part of one
:class:`~.state.ImportState`; :func:`.finish.read` makes the result."""


def from_gltf(data: bytes, *, folder: PathLike | None = None, version: str | None = None,
              name: str = "model", animation: str | None = None) -> GltfImport:
    """Import glTF JSON or GLB bytes. ``folder`` is where a ``.gltf``'s files are (none are read
    without it); ``version`` the SOD version to make (default: the file's own, else 1.8);
    ``name`` the model's name, which generic names of a file from another tool are made
    specific with and every texture name of such a file begins with (:mod:`.names`);
    ``animation`` the name (or index) of the glTF animation to import where a file has several
    (default: the first; :func:`.animation.chosen`).

    Raises :class:`GltfImportError` (a :class:`~sodschema.base.errors.SodError`) for any malformed
    input, naming the JSON path.
    """
    if version is not None and version not in supported():
        raise GltfImportError(f"version {version!r} cannot be written ({', '.join(supported())})")
    doc = Document(data, Path(folder) if folder is not None else None)
    st = ImportState(doc=doc, asked_version=version, model=name or "model", asked_animation=animation)
    try:
        for stage in STAGES:
            stage(st)
        return finish.read(st)
    except RecursionError:  # pragma: no cover - every walk here is iterative
        raise GltfImportError("the glTF nests too deeply") from None


def load_gltf(path: PathLike, version: str | None = None, *, animation: str | None = None) -> GltfImport:
    """Import the ``.gltf`` or ``.glb`` at ``path`` (its resources from its own folder); the
    model's name is :func:`model_name` of it, ``animation`` as :func:`from_gltf` takes it."""
    p = Path(path)
    return from_gltf(p.read_bytes(), folder=p.parent, version=version, name=model_name(p), animation=animation)


GENERIC_STEMS = ("scene",)
"""File names that say nothing of the model: every Sketchfab download is ``scene.gltf`` (or
``scene.glb``) in a folder named after the model."""


def model_name(path: PathLike) -> str:
    """The name of the model in the file at ``path``: its stem, or its folder's name where the
    stem is a generic one (:data:`GENERIC_STEMS`, any case), so ``ncc-1701/scene.gltf`` is
    ``ncc-1701``.

    >>> model_name("downloads/ncc-1701/scene.gltf"), model_name("ships/akira.glb")
    ('ncc-1701', 'akira')
    """
    p = Path(path)
    if p.stem.lower() in GENERIC_STEMS:
        folder = p.resolve().parent.name if not p.parent.name else p.parent.name
        if folder:
            return folder
    return p.stem
