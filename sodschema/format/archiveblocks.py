"""The building blocks of the game's ``.zfs`` archives, beside the SOD blocks of
:mod:`sodschema.format.blocks`: fixed-size names, ciphered data, data placed by offset and a
chain of directory blocks. This module holds the blocks that place data: :class:`At`,
:class:`Placed` and :class:`Directory`; the names and the ciphered data, stored where they
stand, are :mod:`sodschema.format.archivefields` (importable from here too). Each is a
construct class with the same declarations as the SOD blocks (see
:class:`sodschema.format.walk.Block`) and raises :class:`FieldError` alone, of the archive's
kinds (:mod:`sodschema.base.errors`).
"""

from __future__ import annotations

from typing import Any, Callable

from construct import Construct, Int32ul, ListContainer, Rebuild, Subconstruct, evaluate, stream_read, stream_write

from .archivefields import Ciphered, FixedText
from .blocks import FieldError, bytes_left
from ..base import errors

__all__ = ["FixedText", "Ciphered", "At", "Placed", "Directory", "CURSOR"]


def _find(context, key: str) -> Any:
    """``key`` of the nearest context, from ``context`` outwards; ``None`` where none holds it."""
    while context is not None:
        if key in context:
            return context[key]
        context = context.get("_")
    return None


CURSOR = "_cursor"
"""The context key where a :class:`Directory` being built keeps the offset where the next
placed data goes (a one-item list, moved on by each :class:`At`)."""


class At(Subconstruct):
    r"""A field stored elsewhere: at the absolute byte offset ``offset`` (an expression, an
    earlier field), not where it is declared, where it takes no bytes.

    Reading, an offset past the end of the data is refused. Building writes the field at its
    offset and, inside a :class:`Directory`, moves the directory's cursor past it.

    >>> from construct import Bytes, Int8ul, Struct, this
    >>> Struct("offset" / Int8ul, "data" / At(this.offset, Bytes(2))).parse(b"\x03xyAB").data
    b'AB'
    """

    parts = ("subcon",)
    same_in_every_version = True
    fast = False

    def __init__(self, offset: Any, subcon) -> None:
        super().__init__(subcon)
        self.offset = offset

    def _offset(self, stream, context, path) -> int:
        offset = evaluate(self.offset, context)
        if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
            raise FieldError(f"offset {offset!r} is not a byte offset", path=path)
        return offset

    def _parse(self, stream, context, path):
        offset = self._offset(stream, context, path)
        here = stream.tell()
        end = here + (bytes_left(stream) or 0)
        if offset > end:
            raise FieldError(kind=errors.OutOfRangeError, what="offset", value=offset,
                             allowed=f"at most {end:,}, the end of the data", path=path)
        stream.seek(offset)
        value = self.subcon._parsereport(stream, context, path)
        stream.seek(here)
        return value

    def _build(self, obj, stream, context, path):
        offset = self._offset(stream, context, path)
        here = stream.tell()
        stream.seek(offset)
        self.subcon._build(obj, stream, context, path)
        cursor = _find(context, CURSOR)
        if cursor is not None:
            cursor[0] = max(cursor[0], stream.tell())
        stream.seek(here)
        return obj

    def _sizeof(self, context, path):
        return 0  # none where it is declared

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, obj, context, path)  # the bytes it adds to the file


class Placed(Rebuild):
    r"""An offset, written from where the layout places the field ``of``; never set by a user.

    Reading, an offset past the end of the data is refused, at this field.

    ``follows``: the field ``of`` starts right after this one. Otherwise it is placed data
    (an :class:`At` field) of a record in a :class:`Directory`, which goes where the
    directory's cursor is: after its directory block and the data placed before it.

    >>> from construct import Bytes, Int8ul, Struct
    >>> Struct("skip" / Bytes(2), "first" / Placed(Int8ul, "rest", follows=True), "rest" / Bytes(1)).build(
    ...     {"skip": b"..", "rest": b"!"})
    b'..\x03!'
    """

    parts = ("subcon",)
    same_in_every_version = True
    fast = False

    def __init__(self, subcon, of: str, *, follows: bool = False) -> None:
        super().__init__(subcon, 0)
        self.of = of
        self.follows = follows

    def _parse(self, stream, context, path):
        offset = self.subcon._parsereport(stream, context, path)
        end = stream.tell() + (bytes_left(stream) or 0)
        if isinstance(offset, int) and offset > end:  # refused here, where the offset is read
            raise FieldError(kind=errors.OutOfRangeError, what=f"the offset of {self.of}", value=offset,
                             allowed=f"at most {end:,}, the end of the data", path=path)
        return offset

    def _value(self, stream, context, path) -> int:
        if self.follows:
            return stream.tell() + self.subcon.sizeof()
        cursor = _find(context, CURSOR)
        if cursor is None:
            raise FieldError(f"the offset of {self.of} is placed by a directory, and there is none here", path=path)
        return cursor[0]

    def _build(self, obj, stream, context, path):
        return self.subcon._build(self._value(stream, context, path), stream, context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return self.subcon.sizeof()


class Directory(Construct):
    r"""Records listed in a chain of directory blocks. A block is the offset of the next block
    (0 after the last), then a fixed number of record slots; the records fill the slots in
    order, block after block, and the slots after the last record are zero bytes. There are
    as many blocks as the records take, and one even for no record.

    Reading follows the offsets wherever they point, and refuses a chain that loops, a block
    past the end of the data, fewer or more blocks than the records take, slots after the
    last record that are not empty, and more records than the data could hold (before
    reading any). Building places each block, then the data its records hold at an offset,
    in order, then the next block: the layout of both stock archives.

    ``first`` (the first block's offset), ``count`` and ``per_block`` are expressions; the
    value is the records as one list, ``item`` their record, ``link`` the link's integer.

    >>> from construct import Int8ul, Struct, this
    >>> from sodschema.format.blocks import Count
    >>> LISTED = Struct("count" / Count(Int8ul, "items"), "first" / Placed(Int8ul, "items", follows=True),
    ...                 "items" / Directory(this.first, this.count, 2, Int8ul, link=Int8ul))
    >>> LISTED.build({"items": [7, 8, 9]})  # two to a block: blocks at 2 and at 5
    b'\x03\x02\x05\x07\x08\x00\t\x00'
    >>> LISTED.parse(b"\x03\x02\x05\x07\x08\x00\t\x00")["items"]
    ListContainer([7, 8, 9])
    """

    parts = ("item", "link")
    same_in_every_version = True
    fast = False

    LINK = "next_block"
    """The name of a block's link in field paths (``entries -> next_block[2]``)."""
    EMPTY = "empty_slots"
    """The name of a block's slots after the last record in field paths."""

    def __init__(self, first: Any, count: Any, per_block: Any, item, link=Int32ul) -> None:
        super().__init__()
        self.first = first
        self.count = count
        self.per_block = per_block
        self.item = item
        self.link = link

    def blocks(self, count: int, per_block: int) -> int:
        """How many blocks ``count`` records take."""
        return max(1, -(-count // per_block))

    def _shape(self, context, path) -> tuple[int, int]:
        """(records per block, bytes of one slot)."""
        per = evaluate(self.per_block, context)
        if isinstance(per, bool) or not isinstance(per, int) or per < 1:
            raise FieldError(kind=errors.DirectoryError, problem="no_slots", at=per, path=path)
        return per, self.item._sizeof(context, path)

    def block_size(self, per_block: int, slot: int) -> int:
        return self.link.sizeof() + per_block * slot

    def _parse(self, stream, context, path):
        return self.follow(stream, context, path,
                           lambda link_path: self.link._parsereport(stream, context, link_path),
                           lambda item_path: self.item._parsereport(stream, context, item_path),
                           lambda empty_path, size: stream_read(stream, size, empty_path))

    def follow(self, stream, context, path: str, read_link: Callable[[str], int], read_item: Callable[[str], Any],
               read_empty: Callable[[str, int], bytes]) -> ListContainer:
        """Read the directory by following its chain, with every check: ``read_link(path)``
        reads a block's link, ``read_item(path)`` one record, ``read_empty(path, size)`` the
        empty slots after the last record, each where the stream is. The parse reads with the
        blocks themselves; a tool that records what it reads passes its own readers."""
        count = evaluate(self.count, context)
        per, slot = self._shape(context, path)
        here = stream.tell()
        end = here + (bytes_left(stream) or 0)
        if count * slot > end:
            raise FieldError(kind=errors.OutOfRangeError, what="record count", value=count,
                             allowed=f"{slot}-byte records cannot fit in {end:,} bytes of data", path=path)
        size = self.block_size(per, slot)
        want = self.blocks(count, per)
        items = ListContainer()
        seen: set[int] = set()
        at = evaluate(self.first, context)
        link_at = None
        for block in range(want):
            if at == 0:
                _fail_at(stream, link_at, path, problem="short", block=block, records=count, blocks=want)
            if at in seen:
                _fail_at(stream, link_at, path, problem="loop", block=block, at=at)
            if at + size > end:
                _fail_at(stream, link_at, path, problem="past_end", block=block, at=at, size=size, end=end)
            seen.add(at)
            stream.seek(at)
            link_at = at
            following = read_link(f"{path} -> {self.LINK}[{block}]")
            used = min(per, count - len(items))
            for _ in range(used):
                index = context._index = len(items)
                items.append(read_item(f"{path}[{index}]"))
            empty_at = stream.tell()
            rest = read_empty(f"{path} -> {self.EMPTY}[{block}]", (per - used) * slot)
            if rest.strip(b"\0"):
                _fail_at(stream, empty_at + len(rest) - len(rest.lstrip(b"\0")), path, problem="not_empty",
                         block=block)
            at = following
        if at in seen:
            _fail_at(stream, link_at, path, problem="loop", at=at)
        if at != 0:
            _fail_at(stream, link_at, path, problem="long", at=at, records=count, blocks=want)
        stream.seek(end)
        return items

    def _build(self, obj, stream, context, path):
        if not isinstance(obj, (list, tuple)):
            raise FieldError(f"expected a list, got {type(obj).__name__}", path=path)
        count = evaluate(self.count, context)
        per, slot = self._shape(context, path)
        if count != len(obj):
            raise FieldError(f"count {count} does not match {len(obj)} records", path=path)
        size = self.block_size(per, slot)
        cursor = [stream.tell()]
        context[CURSOR] = cursor
        want = self.blocks(count, per)
        for block in range(want):
            at = cursor[0]
            cursor[0] = at + size
            stream.seek(at)
            stream_write(stream, bytes(self.link.sizeof()), self.link.sizeof(), path)
            group = obj[block * per:(block + 1) * per]
            for i, item in enumerate(group):
                index = context._index = block * per + i
                self.item._build(item, stream, context, f"{path}[{index}]")
            stream_write(stream, bytes((per - len(group)) * slot), (per - len(group)) * slot, path)
            stream.seek(at)
            self.link._build(cursor[0] if block + 1 < want else 0, stream, context, path)
        stream.seek(cursor[0])
        del context[CURSOR]
        return obj

    def _sizeof(self, context, path):
        raise FieldError("the size of a directory depends on its records", path=path)

    def sizeof_value(self, obj, context, path, size_of):
        if not isinstance(obj, (list, tuple)):
            raise FieldError(f"expected a list, got {type(obj).__name__}", path=path)
        per, slot = self._shape(context, path)
        want = self.blocks(len(obj), per)
        total = want * self.link.sizeof() + (want * per - len(obj)) * slot
        for i, item in enumerate(obj):
            context._index = i
            total += size_of(self.item, item, context, f"{path}[{i}]")
        return total


def _fail_at(stream, offset: int | None, path: str, **fields: Any) -> None:
    """Raise a :class:`~sodschema.base.errors.DirectoryError` of ``fields`` for the bytes at
    ``offset`` (a read there, so the codec reports it)."""
    if offset is not None:
        stream.seek(offset)
        stream.read(0)
    raise FieldError(kind=errors.DirectoryError, path=path, **fields)
