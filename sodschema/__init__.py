"""sodschema: the Storm3D Object Definition (SOD) format of Star Trek: Armada I and II.

One construct schema (:mod:`sodschema.format.schema`) describes the whole layout; parse, build and
size are derived from it::

    import sodschema
    sod = sodschema.load("ship.sod")
    sod.nodes[0].name
    sodschema.save(sod, "copy.sod")      # byte for byte the same file
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
from types import ModuleType
from typing import TYPE_CHECKING, Any, Sequence, cast

if TYPE_CHECKING:  # the names, for type checkers; at run time they are imported on first use
    import importlib.abc

    from .codec import build, load, parse, save, sizeof
    from .base.errors import (
        ArchiveError,
        BadMagicError,
        BuildOutOfRangeError,
        DirectoryError,
        EntryNameError,
        OutOfRangeError,
        ParseOutOfRangeError,
        SodBuildError,
        SodError,
        SodParseError,
        TrailingBytesError,
        TruncatedError,
        UnsupportedVersionError,
    )
    from .format.model import (
        AnimationChannel,
        AnimationReference,
        ChannelType,
        CullType,
        LegacyEntry,
        LightingMaterial,
        LightingModel,
        Mesh,
        Node,
        NodeType,
        Sod,
        Texture,
        Polygon,
        VertexLightingGroup,
        identity_matrix,
    )
    from .format.tree import TreeNode, node_tree
    from .format.versions import SUPPORTED, VERSIONS, Version

_FROM: dict[str, str] = {
    **dict.fromkeys(("build", "load", "parse", "save", "sizeof"), "codec"),
    **dict.fromkeys(("SodBuildError", "SodError", "SodParseError", "TruncatedError", "BadMagicError",
                     "TrailingBytesError", "OutOfRangeError", "ParseOutOfRangeError", "BuildOutOfRangeError",
                     "UnsupportedVersionError", "ArchiveError", "DirectoryError", "EntryNameError"), "base.errors"),
    **dict.fromkeys(("AnimationChannel", "AnimationReference", "ChannelType", "CullType", "LegacyEntry",
                     "LightingMaterial", "LightingModel", "Mesh", "Node", "NodeType", "Sod", "Texture", "Polygon",
                     "VertexLightingGroup", "identity_matrix"), "format.model"),
    **dict.fromkeys(("TreeNode", "node_tree"), "format.tree"),
    **dict.fromkeys(("SUPPORTED", "VERSIONS", "Version"), "format.versions"),
}
"""Where each public name lives. ``import sodschema`` imports none of them (nor numpy): the
``sod`` command's start-up pays only for what the command it runs needs."""


MODULES: dict[str, str] = {
    "strategies": "derived.strategies",
    "jsonform": "derived.jsonform",
    "explain": "derived.hexview",
    "scene": "semantics.scene",
    "validate": "semantics.checks",
    "versionconv": "semantics.versionconv",
    "zfs": "game.zfsarchives",
    "odf": "game.odf",
    "check": "game.modcheck",
    "render": "preview.picture",
}
"""The modules users import by a short public name (``import sodschema.strategies``,
``from sodschema.zfs import load``), and the module of the folders that holds each. The name
is the module itself (``sodschema.zfs is sodschema.game.zfsarchives``), imported when first asked
for; ``sodschema.gltf`` and ``sodschema.blender`` are folders of their own."""


class _PublicNames:
    """Finds ``sodschema.<name>`` of :data:`MODULES`: the module behind it, under both names.
    A meta path finder and loader by its methods (``find_spec``, ``create_module``,
    ``exec_module``); not derived from ``importlib.abc``, whose import costs every command's
    start-up about 18 ms (``python -X importtime``)."""

    def find_spec(self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None):
        if fullname.startswith(f"{__name__}.") and fullname[len(__name__) + 1:] in MODULES:
            return importlib.machinery.ModuleSpec(fullname, cast("importlib.abc.Loader", self))
        return None

    def __init__(self) -> None:
        self.specs: dict[str, Any] = {}

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = importlib.import_module(f"{__name__}.{MODULES[spec.name[len(__name__) + 1:]]}")
        self.specs[module.__name__] = module.__spec__  # the import system puts the alias's spec on it next
        return module

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__ = self.specs.pop(module.__name__, module.__spec__)  # its own spec back


if not any(isinstance(finder, _PublicNames) for finder in sys.meta_path):
    sys.meta_path.append(_PublicNames())


_LIVE = frozenset(("SUPPORTED", "VERSIONS"))
"""Names read from ``versions.TABLE`` each time they are asked for, never kept here: a copy
would go stale when the table changes (a new row is one replacement of ``versions.TABLE``)."""


def __getattr__(name: str) -> Any:
    """A public name (``sodschema.Sod``) or a submodule (``sodschema.semantics.scene``), imported when
    first asked for."""
    module = _FROM.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
        if name not in _LIVE:
            globals()[name] = value
        return value
    if not name.startswith("_"):
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise  # a module the submodule needs is missing: say so, not "no attribute"
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__version__ = "0.1.0"

__all__ = [
    "parse",
    "build",
    "sizeof",
    "load",
    "save",
    "SodError",
    "SodParseError",
    "SodBuildError",
    "TruncatedError",
    "BadMagicError",
    "TrailingBytesError",
    "OutOfRangeError",
    "ParseOutOfRangeError",
    "BuildOutOfRangeError",
    "UnsupportedVersionError",
    "ArchiveError",
    "DirectoryError",
    "EntryNameError",
    "Sod",
    "LegacyEntry",
    "LightingMaterial",
    "LightingModel",
    "Node",
    "NodeType",
    "Mesh",
    "CullType",
    "Texture",
    "Polygon",
    "VertexLightingGroup",
    "AnimationChannel",
    "ChannelType",
    "AnimationReference",
    "identity_matrix",
    "TreeNode",
    "node_tree",
    "Version",
    "VERSIONS",
    "SUPPORTED",
]
"""The public names, written out for the tools that read ``__all__`` (linters, type checkers,
``from sodschema import *``); ``tests/test_project.py`` checks that it, :data:`_FROM` and the
``TYPE_CHECKING`` imports name the same ones."""
