"""Every building block class of this package, by name: the one place a walker imports them
from (``from ..format import kinds``, then ``kinds.Guard``), beside construct's own blocks.

The vocabulary itself, with what each block declares, is :data:`sodschema.format.walk.BLOCKS`.

>>> kinds = __import__("sodschema.format.kinds", fromlist=["kinds"])
>>> kinds.Guard.__module__, kinds.Directory.__module__
('sodschema.format.blocks', 'sodschema.format.archiveblocks')
"""

from __future__ import annotations

from .archiveblocks import At, Ciphered, Directory, FixedText, Placed
from .blocks import BulkArray, ByVersion, Count, Float32, Guard, Identifier, IntEnumField, Items, Magic, Unknown
from .blocks import VersionField
from .hints import Hinted
from .records import Record

__all__ = ["At", "BulkArray", "ByVersion", "Ciphered", "Count", "Directory", "FixedText", "Float32", "Guard",
           "Hinted", "Identifier", "IntEnumField", "Items", "Magic", "Placed", "Record", "Unknown", "VersionField"]
