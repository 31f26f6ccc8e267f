"""The walk of the strategies: a value drawn for each field of a schema, in the order of the
bytes (:func:`from_schema`), by one rule per kind of value a leaf holds and per block that needs
its own: guards evaluated against the version and the fields drawn before, switches following
their key, derived counts left for build, counted lists and arrays of a drawn length."""

from __future__ import annotations

import functools
from typing import Any, Callable

from construct import (
    Construct,
    Container,
    ListContainer,
    Renamed,
    Struct,
    Switch,
    evaluate,
)
from hypothesis import strategies as st

from ..format import kinds
from ..format.hints import Hint
from ..format import versions as version_table
from ..format.versions import version_named
from ..format.valuekinds import Float, Integer, Raw, Text
from ..format.walk import Walker, fields_of, path_of, record_context, root_context, unwrap, value_of
from .drawarrays import DEFAULT_SIZES, NO_HINT, PLAUSIBLE_FLOATS, Sizes, bulk_array, cached, length_of, lookup
from .drawtext import entry_name, text_value

__all__ = ["from_schema"]


def from_schema(
    schema: Construct,
    *,
    version: str | None = "1.8",
    plausible: bool = True,
    sizes: Sizes | None = None,
) -> st.SearchStrategy[Any]:
    """Values that ``schema`` builds, drawn by walking it (any schema of our primitives)."""
    supported = version_table.SUPPORTED
    if version is not None and version not in supported:
        raise ValueError(f"unknown or unsupported version {version!r}; versions: {', '.join(supported)}")
    versions = st.just(version) if version is not None else st.sampled_from(supported)
    sizes = sizes or Sizes(knobs=dict(DEFAULT_SIZES))

    @st.composite
    def values(draw):
        walk = _Drawer(draw, plausible, sizes, draw(versions))
        root = root_context()
        return walk.value(schema, root, NO_HINT, None, "")

    return values()


# --------------------------------------------------------------------------------------------
# the walk: one rule per kind of value and per block that needs its own


class _Drawer(Walker):
    """Draws a value of the schema: a rule per block, ``rule(walk, con, ctx, hint, only, name)``."""

    name = "strategies"
    through = Walker.through | {kinds.Ciphered, kinds.At}  # the plain data, wherever it is stored

    def __init__(self, draw: Callable, plausible: bool, sizes: Sizes, version: str) -> None:
        self.draw = draw
        self.plausible = plausible
        self.sizes = sizes
        self.version = version

    def value(self, con, ctx: Container, hint: Hint, only: tuple | None, name: str | None) -> Any:
        """A value for ``con`` in ``ctx``. ``only``: the values a later switch can follow."""
        return self.visit(con, ctx, hint, only, name)

    # -- helpers the rules share

    def hinted(self, hint: Hint) -> Hint:
        """The hint that applies at this level: none at all when structural."""
        return hint if self.plausible else NO_HINT

    def length(self, hint: Hint, ceiling: int | None = None) -> int:
        high = self.sizes.limit(hint.size)
        low = 0
        plausible = self.hinted(hint)
        if plausible.items is not None:
            low, high = max(low, plausible.items[0]), min(high, plausible.items[1])
        if ceiling is not None:
            high = min(high, ceiling)
        low = min(low, high)
        return self.draw(cached(st.integers, low, high))


def _hinted(walk: _Drawer, con: kinds.Hinted, ctx, hint, only, name):
    # the outer (field-level) hint refines the inner (type-level) one
    return walk.value(con.subcon, ctx, _merged(con.hint, hint), only, name)


@functools.lru_cache(maxsize=1024)
def _merged(inner: Hint, outer: Hint) -> Hint:
    return inner.merged(outer)


def _renamed(walk, con: Renamed, ctx, hint, only, name):
    return walk.value(con.subcon, ctx, hint, only, con.name or name)


def _record(walk, con: kinds.Record, ctx, hint, only, name):
    return con._decode(walk.value(con.subcon, ctx, hint, only, name), ctx, name or "")


@functools.lru_cache(maxsize=256)
def _switch_keys(struct: Struct) -> dict[str, tuple]:
    """Fields that key a switch with no default case: only the switch's keys can be built."""
    keys: dict[str, tuple] = {}
    for sc in struct.subcons:
        inner = unwrap(sc)[0]
        key = path_of(inner.keyfunc) if isinstance(inner, Switch) else None
        if key is not None and len(key) == 1 and isinstance(inner.default, kinds.Unknown):
            keys[key[0]] = tuple(sorted(inner.cases))
    return keys


def _struct(walk, con: Struct, ctx, hint, only, name):
    # _siblings: the list this record is an item of (for unique names), for this struct only
    inner = record_context(ctx)
    inner._siblings = ctx.get("_items")
    ctx._items = None
    keys = _switch_keys(con)
    result = Container()
    for sc in con.subcons:
        if isinstance(unwrap(sc)[0], (kinds.Count, kinds.Placed)):
            continue  # derived: build computes it
        value = walk.value(sc, inner, NO_HINT, keys.get(sc.name), sc.name)
        if sc.name:
            inner[sc.name] = value
            result[sc.name] = value
    return result


def _guard(walk, con: kinds.Guard, ctx, hint, only, name):
    if not evaluate(con.condition, ctx):
        return None
    return walk.value(con.subcon, ctx, hint, only, name)


def _items(walk, con: kinds.Items, ctx, hint, only, name):
    n = walk.length(hint)
    if walk.plausible and any(length_of(lookup(ctx, target)) == 0 for target in _indexed_by_items(con)):
        n = 0  # an item needs something to index (a polygon's corners: vertices), and there is none
    return _list(walk, con.subcon, ctx, name, n)


def _list(walk, item, ctx, name, n: int) -> ListContainer:
    """``n`` items of ``item``, each seeing the list so far (``_items``) and its ``_index``."""
    items = ListContainer()
    if name:
        ctx[name] = items  # visible while it grows: later items refer to earlier ones
    outer_items, outer_index = ctx.get("_items"), ctx.get("_index")
    for i in range(n):
        ctx._items, ctx._index = items, i
        items.append(walk.draw(_item(walk, item, ctx, name)))
    ctx._items, ctx._index = outer_items, outer_index
    return items


@functools.lru_cache(maxsize=None)
def _indexed_by_items(con: kinds.Items) -> tuple[str, ...]:
    """The fields that every plausible item of ``con`` indexes: those of an index array of
    its record whose hint asks for at least one item."""
    record = unwrap(con.subcon)[0]
    if not isinstance(record, kinds.Record):
        return ()
    return tuple(t for f in fields_of(record) if f.hint.items and f.hint.items[0] > 0 for t in f.hint.indexes)


@st.composite
def _item(draw: Callable, walk: _Drawer, con: Construct, ctx: Container, name: str | None) -> Any:
    """One item of a counted list, drawn as a strategy of its own so that its draws form one
    span: the shrinker can then drop a whole item (lowering the count and deleting the
    item's span together) instead of misaligning every draw after it."""
    outer, walk.draw = walk.draw, draw
    try:
        return walk.value(con, ctx, NO_HINT, None, name)
    finally:
        walk.draw = outer


def _switch(walk, con: Switch, ctx, hint, only, name):
    case = con.cases.get(evaluate(con.keyfunc, ctx), con.default)
    return walk.value(case, ctx, hint, only, name)


def _unknown(walk, con: kinds.Unknown, ctx, hint, only, name):
    raise TypeError(f"field {name!r}: {con.what}")  # _switch_keys keeps the walk away from it


def _version(walk, con: kinds.VersionField, ctx, hint, only, name):
    return walk.version


def _magic(walk, con: kinds.Magic, ctx, hint, only, name):
    values = walk.hinted(hint).values or con.values
    if walk.plausible:  # the magic real files of this version carry, where the table knows it
        real = version_named(walk.version).magic
        values = (real,) if real in values else values
    return con._decode(walk.draw(cached(st.sampled_from, tuple(values))), ctx, name)


def _enum(walk, con: kinds.IntEnumField, ctx, hint, only, name):
    if only is not None:
        raw = cached(st.sampled_from, tuple(only))
    elif walk.plausible:
        raw = cached(st.sampled_from, hint.values or con.stored_values(walk.version))  # what a member is stored as
    else:
        raw = _ints(con.subcon)
    return con._decode(walk.draw(raw), ctx, name)


def _ints(con: Construct) -> st.SearchStrategy[int]:
    kind = value_of(con)  # a leaf holding an Integer
    return cached(st.integers, kind.low, kind.high)


def _integer(walk, con, ctx, hint, only, name):
    if only is not None:
        return walk.draw(cached(st.sampled_from, tuple(only)))
    if hint.size is not None and not (walk.plausible and hint.values):
        # an integer that sets a size (bytes of a name, records of a block): at least 1, and
        # bounded by its knob at both levels, so that what is drawn builds and stays small
        return walk.draw(cached(st.integers, 1, max(1, walk.sizes.limit(hint.size))))
    values = walk.hinted(hint).values
    return walk.draw(cached(st.sampled_from, tuple(values)) if values else _ints(con))


def _float(walk, con, ctx, hint, only, name):
    kind = value_of(con)
    if not walk.plausible:  # any bit pattern: NaN payloads, infinities, subnormals
        return kind.bits.type(walk.draw(cached(st.integers, 0, (1 << (8 * kind.size)) - 1))).view(kind.dtype)
    if hint.values:
        return kind.dtype.type(walk.draw(cached(st.sampled_from, tuple(hint.values))))
    low, high = hint.floats or PLAUSIBLE_FLOATS
    return kind.dtype.type(walk.draw(cached(st.floats, low, high, width=8 * kind.size)))


def _raw_bytes(walk, con, ctx, hint, only, name):
    kind = value_of(con)
    if kind.greedy:  # to the end of the data
        return walk.draw(cached(st.binary, max_size=walk.sizes.name))
    counted = path_of(kind.length)
    if counted is not None and len(counted) == 1 and counted[0] not in ctx:  # a derived count: drawn here
        return walk.draw(cached(st.binary, max_size=walk.sizes.limit(hint.size)))
    n = evaluate(kind.length, ctx)
    return walk.draw(cached(st.binary, min_size=n, max_size=n))


def _directory(walk, con: kinds.Directory, ctx, hint, only, name):
    return _list(walk, con.item, ctx, name, walk.length(hint))


def _nothing(walk, con, ctx, hint, only, name):
    return None  # a count: build derives it


_Drawer.rules.update({
    kinds.Hinted: _hinted,
    Renamed: _renamed,
    kinds.Record: _record,
    Struct: _struct,
    kinds.Guard: _guard,
    kinds.ByVersion: lambda walk, con, ctx, hint, only, name: walk.value(con.chosen(ctx), ctx, hint, only, name),
    kinds.Count: _nothing,
    kinds.Items: _items,
    Switch: _switch,
    kinds.Unknown: _unknown,
    kinds.VersionField: _version,
    kinds.Magic: _magic,
    kinds.IntEnumField: _enum,
    kinds.BulkArray: bulk_array,
    kinds.FixedText: entry_name,  # a file name: no separator, unique without case
    kinds.Placed: _nothing,
    kinds.Directory: _directory,
})

# one rule per kind of value a leaf holds (sodschema.format.valuekinds)
_Drawer.values.update({
    Integer: _integer,
    Float: _float,
    Raw: _raw_bytes,
    Text: text_value,
})
