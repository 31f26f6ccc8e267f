"""The Kaitai spec of the game's ``.zfs`` archives, as plain data (``spec/zfs.ksy``): the
directory's chain of blocks, the ciphered data and the fields stored at an offset.
"""

from __future__ import annotations

from typing import Any

from ..format import kinds
from .docs import (
    Field,
    RecordType,
    blocks_in,
    first_sentence,
    fixed_size,
    layout,
    reference_offsets,
)
from ..format.archive import ARCHIVE
from ..format.walk import kaitai_name, path_of, unwrap
from .ksytypes import DIRECTORY_BLOCK, KEY_BYTES, TAIL, KsyError, field_type, int_type, ksy_expr, seq_entry

__all__ = ["archive_ksy_spec"]


def _placed(f: Field) -> bool:
    """Whether a field is read elsewhere (an instance at a position), not in the sequence."""
    return "pos" in field_type(f.con, f.record)


def _entries(rt: RecordType) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """A record's sequence and its instances (fields at an offset), each with its doc."""
    seq, instances = [], {}
    for f in rt.fields:
        if not _placed(f):
            seq.append(seq_entry(f))
            continue
        keys = field_type(f.con, rt)
        tail = keys.pop(TAIL, None)
        instances[f.name] = {**keys, "doc": f.doc}
        if tail is not None:
            instances[f.name + TAIL] = {**tail, "doc": f"the last bytes of {f.name} (size % {kinds.Ciphered.WORD}), stored plain"}
    return seq, instances


def _key_fields(records: list[RecordType]) -> list[str]:
    """The root fields the ciphers of ``records`` take their keys from (``_root.key`` -> ``key``)."""
    names: list[str] = []
    for con in blocks_in(records):
        if isinstance(con, kinds.Ciphered):
            parts = path_of(con.key)
            if parts is None or parts[:-1] not in ((), ("_root",)):
                raise KsyError(f"a cipher's key that is not a field of the root: {con.key!r}")
            if parts[-1] not in names:
                names.append(parts[-1])
    return names


def _in_block(expr: str, root: RecordType) -> str:
    """A root field named in a directory block's type: through ``_root``."""
    names = {f.name for f in root.fields}
    if expr not in names:
        raise KsyError(f"a directory's {expr!r} is not a field of {root.name}")
    return f"_root.{expr}"


def _block_type(con: kinds.Directory, root: RecordType) -> dict[str, Any]:
    """One directory block: its link, its records (``used``), its empty slots, the next block."""
    count = _in_block(ksy_expr(con.count, root), root)
    per = _in_block(ksy_expr(con.per_block, root), root)
    item = unwrap(con.item)[0]
    slot_parts, fixed = [], 0
    for f in layout(item)[0].fields:
        size = fixed_size(f.con)
        if size is None:
            inner = unwrap(f.con)[0]
            if not isinstance(inner, kinds.FixedText):
                raise KsyError(f"a slot of {item.cls.__name__} whose size Kaitai cannot add up ({f.name})")
            slot_parts.append(ksy_expr(inner.length, root))
        else:
            fixed += size
    slot = " + ".join([*slot_parts, str(fixed)])
    left = f"{count} - index * {per}"
    return {
        "doc": f"one directory block: the offset of the next (0 after the last), then {per} slots, "
               "the records first and then empty slots",
        "params": [{"id": "index", "type": "u4", "doc": "the block's number, from 0"}],
        "seq": [
            {"id": kinds.Directory.LINK, "type": int_type(con.link), "doc": "offset of the next block; 0 after the last"},
            {"id": "records", "type": kaitai_name(item.cls.__name__), "repeat": "expr", "repeat-expr": "used"},
            {"id": kinds.Directory.EMPTY, "size": f"({per} - used) * ({slot})",
             "doc": "the slots after the last record: zero bytes"},
        ],
        "instances": {
            "used": {"value": f"{left} < {per} ? {left} : {per}", "doc": "the records in this block"},
            "next": {"pos": kinds.Directory.LINK, "io": "_root._io", "type": f"{DIRECTORY_BLOCK}(index + 1)",
                     "if": f"{kinds.Directory.LINK} != 0", "doc": "the next block"},
        },
    }


def archive_ksy_spec(*, schema: kinds.Record = ARCHIVE) -> dict[str, Any]:
    """The Kaitai spec of the ``.zfs`` archives, as plain data, in a stable order."""
    records = layout(schema)
    root, rest = records[0], records[1:]
    seq, instances = _entries(root)
    offsets = reference_offsets(root)
    for name in _key_fields(records):  # the fields a cipher takes its key from, as the key's bytes
        field = next((f for f in root.fields if f.name == name), None)
        if field is None or offsets.get(name) is None:
            raise KsyError(f"the cipher's key {name!r} is not a field of {root.name} at a fixed offset")
        instances[name + KEY_BYTES] = {"pos": offsets[name], "size": fixed_size(field.con),
                                       "doc": f"{name} as bytes, as the cipher XORs them in turn "
                                              "(little-endian: the word's low byte first)"}
    spec: dict[str, Any] = {
        "meta": {
            "id": "zfs",
            "title": "ZFS archive (.zfs) of Star Trek: Armada",
            "file-extension": ["zfs"],
            "license": "MIT",
            "endian": "le",
        },
        "doc": ("Generated by `sod doc --format zfs-ksy` from the sodschema archive schema "
                "(sodschema/format/archive.py); do not edit by hand. " + first_sentence(root.doc)),
        "seq": seq,
        "instances": instances,
        "types": {},
    }
    types = spec["types"]
    for f in root.fields:
        inner = unwrap(f.con)[0]
        if isinstance(inner, kinds.Directory):
            types[DIRECTORY_BLOCK] = _block_type(inner, root)
    for rt in rest:
        rec_seq, rec_instances = _entries(rt)
        entry: dict[str, Any] = {"doc": first_sentence(rt.doc), "seq": rec_seq}
        if rec_instances:
            entry["instances"] = rec_instances
        types[kaitai_name(rt.name)] = entry
    return spec
