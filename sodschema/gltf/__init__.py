"""glTF 2.0 both ways: the front door of :mod:`sodschema.gltf`.

* :func:`to_gltf` / :func:`save_gltf` export a SOD model (:mod:`.export`), returning a
  :class:`GltfExport`;
* :func:`from_gltf` / :func:`load_gltf` import a ``.gltf`` or ``.glb`` (:mod:`.importer`),
  returning a :class:`GltfImport`; :func:`save_textures` writes its images as the game's TGA
  files; every malformed input is a :class:`GltfImportError`.

The frame change and the extras contract both directions share are :mod:`.contract`; the one
reading of a glTF document (container, buffers, accessors, the glTF numbers by name) is
:mod:`.document`. ``docs/gltf.md`` describes the conventions.
"""

from __future__ import annotations

from .contract import decompose
from .document import GltfImportError
from .export import GltfExport, mirror_matrix, save_gltf, to_gltf
from .importer import GltfImport, from_gltf, load_gltf, save_textures

__all__ = [
    "GltfExport",
    "GltfImport",
    "GltfImportError",
    "decompose",
    "from_gltf",
    "load_gltf",
    "mirror_matrix",
    "save_gltf",
    "save_textures",
    "to_gltf",
]
