"""Hypothesis strategies for SOD files, derived by walking the schema.

Nothing here knows the SOD layout. :func:`from_schema` walks any construct schema built from
our primitives, a rule per construct class (as :func:`sodschema.codec.size_of` does), and
draws a value for each field in the order of the bytes: guards are evaluated against the
version being generated and the fields already drawn, switches follow their key, derived
counts are left for build to compute, counted lists and arrays get a drawn length. A field
added to the schema is generated with no change here.

Two levels:

* **structural** (``plausible=False``): anything the layout can hold: names of any bytes,
  floats of any bit pattern, indices and enum values of any value, references to nothing.
  For testing a reader's robustness.
* **plausible** (``plausible=True``): what the game could load. What a field's type cannot
  say (a face index below the vertex count, a parent that is an earlier node, names in the
  game's character set) is read from the :class:`~sodschema.format.hints.Hint` beside the field in
  the schema.

Both levels always build. Shrinking works through Hypothesis's own draws: each list item is
drawn as a strategy of its own (one span the shrinker can delete along with the count), and
each bulk array (vertices, faces, matrices) is one draw of raw bytes, mapped into the hinted
range at the plausible level, so a failing example shrinks to few nodes, short lists and
zeros (a single empty mesh node, one triangle of index 0). :func:`seeded_examples` draws the
same examples for the same seed (``sod generate`` uses it).

Example::

    from hypothesis import given
    from sodschema.derived.strategies import sods

    @given(sods(version="1.93", max_nodes=4))
    def test_my_reader(sod): ...
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable, Hashable, TypeVar

import numpy as np
from construct import (
    Construct,
    Container,
    ListContainer,
    Renamed,
    Struct,
    Switch,
    evaluate,
)
from hypothesis import HealthCheck, Phase, Verbosity, given, seed as _seed, settings
from hypothesis import strategies as st

from ..format import kinds
from ..codec import build, build_with
from ..format.hints import Hint
from ..format.model import Sod
from ..format.schema import SOD
from ..format.archive import ARCHIVE
from ..format.meshtables import derive_tables
from ..format import versions as version_table
from ..format.versions import version_named
from ..format.valuekinds import Float, Integer, Raw, Text
from ..format.walk import Walker, fields_of, path_of, record_context, root_context, unwrap, value_of

__all__ = ["sods", "sod_files", "archives", "archive_files", "from_schema", "seeded_examples", "Sizes", "DEFAULT_SIZES"]

T = TypeVar("T")


@dataclass(frozen=True)
class Sizes:
    """Upper bounds of what is generated. A list or array names its knob in its hint
    (``Hint(size="nodes")``); one that names none is bounded by ``items``."""

    knobs: dict[str, int] = field(default_factory=dict)
    items: int = 3
    """Any counted list or array whose hint names no knob."""
    name: int = 12
    """Characters of an identifier."""

    def limit(self, knob: str | None) -> int:
        if knob is None:
            return self.items
        return self.knobs.get(knob, self.items)


DEFAULT_SIZES = {"nodes": 6, "vertices": 12, "groups": 3, "faces": 8}
"""The default size knobs of :func:`sods`."""

_NO_HINT = Hint()
_PLAUSIBLE_FLOATS = (-1.0e4, 1.0e4)
"""Plausible range of a float whose hint gives none: finite, and far from float32's limits."""


@functools.lru_cache(maxsize=8192)
def _s(factory: Callable[..., st.SearchStrategy], *args: Any, **kwargs: Any) -> st.SearchStrategy:
    """``factory(*args, **kwargs)``, made once: building and validating a strategy costs more
    than drawing from it, and the walk asks for the same few strategies for every field."""
    return factory(*args, **kwargs)


def sods(
    version: str | None = "1.8",
    plausible: bool = True,
    *,
    max_nodes: int = DEFAULT_SIZES["nodes"],
    max_vertices: int = DEFAULT_SIZES["vertices"],
    max_groups: int = DEFAULT_SIZES["groups"],
    max_faces: int = DEFAULT_SIZES["faces"],
    max_items: int = 3,
    max_name: int = 12,
) -> st.SearchStrategy[Sod]:
    """:class:`~sodschema.Sod` objects of ``version`` (``None``: any supported version).

    ``max_vertices`` bounds vertex positions and texture coordinates per mesh, ``max_groups``
    the vertex-lighting groups per mesh, ``max_faces`` the triangles per group, ``max_items``
    every other list (materials, channels, keys ...), ``max_name`` identifier lengths.
    """
    sizes = Sizes(
        knobs={"nodes": max_nodes, "vertices": max_vertices, "groups": max_groups, "faces": max_faces},
        items=max_items,
        name=max_name,
    )
    for knob, value in (*sizes.knobs.items(), ("items", max_items), ("name", max_name)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ValueError(f"max_{knob} must be an int >= 0, got {value!r}")
    if plausible and max_nodes < 1:
        raise ValueError("a plausible file has a root node: max_nodes must be at least 1")
    if plausible and max_name < 1:
        raise ValueError("plausible names are not empty: max_name must be at least 1")
    models = from_schema(SOD, version=version, plausible=plausible, sizes=sizes)
    return models.map(_tables_follow_meshes) if plausible else models


def _tables_follow_meshes(sod: Sod) -> Sod:
    """A plausible file's tables go with its meshes where the version says they do (1.2): what
    no hint can say, so it is derived after the walk (:func:`sodschema.format.meshtables.derive_tables`)."""
    derive_tables(sod)
    return sod


def sod_files(
    version: str | None = "1.8",
    plausible: bool = True,
    *,
    max_nodes: int = DEFAULT_SIZES["nodes"],
    max_vertices: int = DEFAULT_SIZES["vertices"],
    max_groups: int = DEFAULT_SIZES["groups"],
    max_faces: int = DEFAULT_SIZES["faces"],
    max_items: int = 3,
    max_name: int = 12,
) -> st.SearchStrategy[bytes]:
    """The bytes of SOD files: :func:`sods` with the same arguments, built."""
    return sods(version, plausible, max_nodes=max_nodes, max_vertices=max_vertices, max_groups=max_groups,
                max_faces=max_faces, max_items=max_items, max_name=max_name).map(build)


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
        return walk.value(schema, root, _NO_HINT, None, "")

    return values()


def seeded_examples(strategy: st.SearchStrategy[T], n: int, seed: int | str, *,
                    key: Callable[[T], Hashable] | None = None) -> list[T]:
    """``n`` examples of ``strategy``, the same ones for the same ``seed`` (and ``n``).

    Drawn by Hypothesis's own engine, as a ``@given`` test run would draw them: a test that
    collects its examples, under ``@seed(seed)``, generate phase only, no example database,
    Hypothesis's built-in defaults otherwise (so a loaded test profile cannot change the
    examples). Hash randomisation does not change them either. So the examples vary the way
    Hypothesis varies them (the first is the simplest, sizes spread over the knobs), and the
    same seed gives the same examples with the same Hypothesis version, the same strategy
    and the same modules loaded; another Hypothesis version may draw others. (Hypothesis
    now and then draws a constant found in the source of the *local* modules loaded at the
    time, those not installed in site-packages and not tests: from a source checkout of
    sodschema, or with more of your own modules imported, a few examples can differ. ``sod
    generate`` always loads the same modules, so its files differ only between versions or
    between an installed and a checked-out sodschema.) (``strategy.example()`` is not
    reproducible and is meant for the interactive prompt only.) Should Hypothesis stop before
    ``n`` (it does when a strategy has fewer distinct examples), further runs with seeds
    derived from ``seed`` fill up the list. With ``key``, examples whose keys are equal are
    kept once (``key=lambda b: b`` for distinct files).

    Not for use inside a ``@given`` test (Hypothesis does not nest).
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    out: list[T] = []
    seen: set = set()
    run = 0
    while len(out) < n:
        before = len(out)
        # the first run asks for exactly n; a refill run (after early stops or duplicates)
        # asks for more than are missing, since each run starts from the simplest example
        wanted = n if run == 0 else max(2 * (n - len(out)), 10)
        rules = settings(settings.get_profile("default"), max_examples=wanted, database=None,
                         deadline=None, derandomize=False, phases=(Phase.generate,),
                         suppress_health_check=list(HealthCheck), verbosity=Verbosity.quiet)

        @_seed(seed if run == 0 else f"{seed}/{run}")
        @rules
        @given(strategy)
        def collect(value: T) -> None:
            if len(out) < n:
                if key is not None:
                    k = key(value)
                    if k in seen:
                        return
                    seen.add(k)
                out.append(value)

        collect()
        if len(out) == before:
            raise ValueError(f"the strategy gave {len(out)} distinct examples, not {n}")
        run += 1
    return out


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
        return hint if self.plausible else _NO_HINT

    def length(self, hint: Hint, ceiling: int | None = None) -> int:
        high = self.sizes.limit(hint.size)
        low = 0
        plausible = self.hinted(hint)
        if plausible.items is not None:
            low, high = max(low, plausible.items[0]), min(high, plausible.items[1])
        if ceiling is not None:
            high = min(high, ceiling)
        low = min(low, high)
        return self.draw(_s(st.integers, low, high))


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
        value = walk.value(sc, inner, _NO_HINT, keys.get(sc.name), sc.name)
        if sc.name:
            inner[sc.name] = value
            result[sc.name] = value
    return result


def _guard(walk, con: kinds.Guard, ctx, hint, only, name):
    if not evaluate(con.condition, ctx):
        return None
    return walk.value(con.subcon, ctx, hint, only, name)


def _items(walk, con: kinds.Items, ctx, hint, only, name):
    items = ListContainer()
    if name:
        ctx[name] = items  # visible while it grows: later items refer to earlier ones
    n = walk.length(hint)
    if walk.plausible and any(_length_of(_lookup(ctx, target)) == 0 for target in _indexed_by_items(con)):
        n = 0  # an item needs something to index (a polygon's corners: vertices), and there is none
    outer_items, outer_index = ctx.get("_items"), ctx.get("_index")
    for i in range(n):
        ctx._items, ctx._index = items, i
        items.append(walk.draw(_item(walk, con.subcon, ctx, name)))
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
        return walk.value(con, ctx, _NO_HINT, None, name)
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
    return con._decode(walk.draw(_s(st.sampled_from, tuple(values))), ctx, name)


def _enum(walk, con: kinds.IntEnumField, ctx, hint, only, name):
    if only is not None:
        raw = _s(st.sampled_from, tuple(only))
    elif walk.plausible:
        raw = _s(st.sampled_from, hint.values or con.stored_values(walk.version))  # what a member is stored as
    else:
        raw = _ints(con.subcon)
    return con._decode(walk.draw(raw), ctx, name)


def _ints(con: Construct) -> st.SearchStrategy[int]:
    kind = value_of(con)  # a leaf holding an Integer
    return _s(st.integers, kind.low, kind.high)


def _integer(walk, con, ctx, hint, only, name):
    if only is not None:
        return walk.draw(_s(st.sampled_from, tuple(only)))
    if hint.size is not None and not (walk.plausible and hint.values):
        # an integer that sets a size (bytes of a name, records of a block): at least 1, and
        # bounded by its knob at both levels, so that what is drawn builds and stays small
        return walk.draw(_s(st.integers, 1, max(1, walk.sizes.limit(hint.size))))
    values = walk.hinted(hint).values
    return walk.draw(_s(st.sampled_from, tuple(values)) if values else _ints(con))


def _float(walk, con, ctx, hint, only, name):
    kind = value_of(con)
    if not walk.plausible:  # any bit pattern: NaN payloads, infinities, subnormals
        return kind.bits.type(walk.draw(_s(st.integers, 0, (1 << (8 * kind.size)) - 1))).view(kind.dtype)
    if hint.values:
        return kind.dtype.type(walk.draw(_s(st.sampled_from, tuple(hint.values))))
    low, high = hint.floats or _PLAUSIBLE_FLOATS
    return kind.dtype.type(walk.draw(_s(st.floats, low, high, width=8 * kind.size)))


def _text(walk, con, ctx, hint, only, name):
    """A leaf of text (its kind :class:`~sodschema.format.valuekinds.Text`): at most its
    ``length`` bytes (then it holds no NUL, the padding) or its ``max_length``, in its encoding."""
    plausible = walk.hinted(hint)
    if plausible.refers_to:
        choice = _reference(walk, ctx, plausible)
        if choice is not None:
            return choice
    if plausible.values:
        return walk.draw(_s(st.sampled_from, tuple(plausible.values)))
    kind = value_of(con)
    alphabet = plausible.text or _alphabet(kind.encoding)
    longest = walk.sizes.name
    if kind.length is not None:
        alphabet, longest = alphabet.replace("\0", ""), min(longest, evaluate(kind.length, ctx))
    elif kind.max_length is not None:
        longest = min(longest, kind.max_length)
    text = _s(st.text, alphabet=alphabet, min_size=min(plausible.min_length or 0, longest), max_size=longest)
    value = walk.draw(text)
    if plausible.unique and name:
        taken = {_field_of(item, name) for item in (ctx.get("_siblings") or ())}
        value = _unique(value, taken, alphabet, longest)
    return value


def _unique(value: str, taken: set, alphabet: str, longest: int) -> str:
    """``value``, or made different from every name in ``taken`` by a suffix counted in
    ``alphabet``. Not by filtering: Hypothesis draws short, simple names first, so a filter
    would reject most draws of a list of names; a suffix never rejects, and shrinks with the
    name. The name outgrows ``longest`` only when no shorter unique one is left."""
    base, k = value, 0
    while value in taken:
        k += 1
        suffix, n = "", k
        while n:
            n, digit = divmod(n - 1, len(alphabet))
            suffix = alphabet[digit] + suffix
        value = base[: max(longest - len(suffix), 0)] + suffix
    return value


def _reference(walk, ctx, hint: Hint) -> str | None:
    """A value naming an earlier item (``refers_to``), or ``None`` when nothing can be named."""
    assert hint.refers_to is not None
    list_name, field_name = hint.refers_to.split(".", 1)
    items = _lookup(ctx, list_name)
    items = () if items is None else items
    names = sorted({_field_of(item, field_name) for item in items} - {""})
    if hint.root:
        if not items:
            return ""  # the first item is the root: no parent
        return _pick(walk, names) if names else None
    if hint.optional:
        return _pick(walk, ["", *names])
    return _pick(walk, names) if names else None


def _pick(walk, options: list[str]) -> str:
    """One of ``options`` by a drawn index. Always one draw, even of one option (where
    ``sampled_from`` draws nothing): removing a referenced item then leaves every later draw
    where it was, so the shrinker can remove it."""
    return options[walk.draw(_s(st.integers, 0, len(options) - 1))]


def _lookup(ctx, key: str):
    while ctx is not None:
        if key in ctx:
            return ctx[key]
        ctx = ctx.get("_")
    return None


def _length_of(value) -> int:
    return 0 if value is None else len(value)


def _field_of(item, name: str):
    return item[name] if isinstance(item, dict) else getattr(item, name)


def _alphabet(encoding: str) -> str:
    chars = []
    for code in range(256):
        try:
            if chr(code).encode(encoding) == bytes([code]):
                chars.append(chr(code))
        except UnicodeEncodeError:
            pass
    return "".join(chars)


def _raw_bytes(walk, con, ctx, hint, only, name):
    kind = value_of(con)
    if kind.greedy:  # to the end of the data
        return walk.draw(_s(st.binary, max_size=walk.sizes.name))
    counted = path_of(kind.length)
    if counted is not None and len(counted) == 1 and counted[0] not in ctx:  # a derived count: drawn here
        return walk.draw(_s(st.binary, max_size=walk.sizes.limit(hint.size)))
    n = evaluate(kind.length, ctx)
    return walk.draw(_s(st.binary, min_size=n, max_size=n))


def _fixed_text(walk, con: kinds.FixedText, ctx, hint, only, name):
    size = evaluate(con.length, ctx)
    plausible = walk.hinted(hint)
    alphabet = plausible.text or "".join(c for c in _alphabet(con.encoding) if c not in con.UNSAFE and c != "\0")
    low = max(1, min(plausible.min_length or 1, size))
    value = walk.draw(_s(st.text, alphabet=alphabet, min_size=low, max_size=max(low, min(size, walk.sizes.name))))
    taken = {".", ".."}
    if plausible.unique and name:
        # unique without case where the hint says so: the game looks entries up by name on Windows
        taken |= {_field_of(item, name).lower() for item in (ctx.get("_siblings") or ())}
    if value.lower() in taken:
        value = _unique(value.lower(), taken, "".join(dict.fromkeys(alphabet.lower())), size)
    return value


def _directory(walk, con: kinds.Directory, ctx, hint, only, name):
    items = ListContainer()
    if name:
        ctx[name] = items
    n = walk.length(hint)
    outer_items, outer_index = ctx.get("_items"), ctx.get("_index")
    for i in range(n):
        ctx._items, ctx._index = items, i
        items.append(walk.draw(_item(walk, con.item, ctx, name)))
    ctx._items, ctx._index = outer_items, outer_index
    return items


def _bulk(walk, con: kinds.BulkArray, ctx, hint, only, name):
    spec = con.spec
    plausible = walk.hinted(hint)
    bounds = [_length_of(_lookup(ctx, target)) for target in plausible.indexes]
    if con.count is None:
        shape = spec.item_shape
    else:
        empty_target = any(b == 0 for b in bounds)  # nothing to index: no item can be plausible
        shape = (walk.length(hint, 0 if empty_target else None), *spec.item_shape)
    # One draw of raw bytes for the whole array, not one per element: Hypothesis's cost is per
    # draw, and a mesh holds hundreds of numbers. Zero bytes are the simplest value, so an
    # array shrinks towards zeros (0.0, or the low end of a range without 0; index 0).
    count = int(np.prod(shape, dtype=np.int64))
    if not walk.plausible:  # any bit pattern: NaN payloads, infinities, any index
        return _raw(walk, count, spec.dtype).reshape(shape).copy()
    if spec.dtype.kind == "f":
        low, high = plausible.floats or _PLAUSIBLE_FLOATS
        if plausible.rotation:
            return _transforms(walk, shape, low, high, spec.dtype)
        return _in_range(_raw(walk, count, np.dtype("<u4")), low, high, spec.dtype).reshape(shape)
    if spec.dtype.kind in "ui" and bounds:
        return _indices(walk, spec.dtype, shape, bounds)
    return _raw(walk, count, spec.dtype).reshape(shape).copy()


def _raw(walk, count: int, dtype: np.dtype) -> np.ndarray:
    """``count`` values of ``dtype`` made of drawn bytes."""
    size = count * dtype.itemsize
    return np.frombuffer(walk.draw(_s(st.binary, min_size=size, max_size=size)), dtype=dtype)


def _in_range(bits: np.ndarray, low: float, high: float, dtype: np.dtype) -> np.ndarray:
    """Floats in ``[low, high]`` from uniform uint32s; all-zero bits give 0.0 when the range
    holds it (the origin: where a shrunk vertex belongs), else ``low``."""
    if low <= 0.0 <= high:
        unit = bits.view("<i4").astype(np.float64) / 2.0**31  # [-1, 1), 0 for zero bits
        values = np.where(unit >= 0, unit * high, unit * -low)
    else:
        values = low + (high - low) * (bits.astype(np.float64) / 2.0**32)
    return np.clip(values.astype(dtype), dtype.type(low), dtype.type(high))


def _transforms(walk, shape: tuple, low: float, high: float, dtype: np.dtype) -> np.ndarray:
    """Rotation + position transforms of ``shape`` ``(..., 4, 3)``: a rotation from a drawn
    quaternion (zero bits: no rotation), a position in ``[low, high]`` (zero bits: the origin).
    Items of shape ``(4, 4)`` are the same rows with the fourth column ``(0, 0, 0, 1)``."""
    if shape[-2:] == (4, 4):
        rows = _transforms(walk, (*shape[:-2], 4, 3), low, high, dtype)
        column = np.broadcast_to(np.array([0, 0, 0, 1], dtype)[:, None], (*shape[:-2], 4, 1))
        return np.concatenate([rows, column], axis=-1).astype(dtype)
    if shape[-2:] != (4, 3):
        raise TypeError(f"rotation hint on items of shape {shape[-2:]}, not (4, 3) or (4, 4)")
    count = int(np.prod(shape[:-2], dtype=np.int64))
    q = _raw(walk, 4 * count, np.dtype("<i4")).astype(np.float64).reshape(count, 4)
    q[~q.any(axis=1), 0] = 1.0  # the simplest quaternion is the identity
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    rotation = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=-1),
        np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=-1),
        np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)
    position = _in_range(_raw(walk, 3 * count, np.dtype("<u4")), low, high, np.dtype(np.float64))
    matrices = np.concatenate([rotation, position.reshape(count, 1, 3)], axis=1)
    return matrices.astype(dtype).reshape(shape)


def _indices(walk, dtype: np.dtype, shape: tuple, bounds: list[int]) -> np.ndarray:
    """Index arrays: column ``i`` of the last axis below ``bounds[i]`` (one bound: every value)."""
    if 0 in shape:
        return np.zeros(shape, dtype)
    top = int(np.iinfo(dtype).max)
    limits = np.array([min(b, top + 1) for b in bounds], dtype=np.uint64)
    if len(bounds) > 1 and (not shape or shape[-1] != len(bounds)):
        raise TypeError(f"{len(bounds)} index bounds for items of shape {shape}")
    count = int(np.prod(shape, dtype=np.int64))
    bits = _raw(walk, count, np.dtype("<u4")).astype(np.uint64).reshape(shape)
    return np.ascontiguousarray(bits % (limits if len(bounds) > 1 else limits[0]), dtype=dtype)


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
    kinds.BulkArray: _bulk,
    kinds.FixedText: _fixed_text,  # a file name: no separator, unique without case
    kinds.Placed: _nothing,
    kinds.Directory: _directory,
})

# one rule per kind of value a leaf holds (sodschema.format.valuekinds)
_Drawer.values.update({
    Integer: _integer,
    Float: _float,
    Raw: _raw_bytes,
    Text: _text,
})


# --------------------------------------------------------------------------------------------
# the game's archives


ARCHIVE_SIZES = {"entries": 5, "data": 64, "name": 16, "block": 4}
"""The default size knobs of :func:`archives`: entries, bytes of data per entry, bytes of a
name field (structural level), entries per directory block (structural level)."""


def archives(plausible: bool = True, *, max_entries: int = ARCHIVE_SIZES["entries"],
             max_data: int = ARCHIVE_SIZES["data"], max_name: int = ARCHIVE_SIZES["name"],
             max_per_block: int = ARCHIVE_SIZES["block"]) -> st.SearchStrategy[Any]:
    """:class:`~sodschema.format.archive.Archive` objects, drawn by walking
    :data:`~sodschema.format.archive.ARCHIVE` as :func:`sods` walks the SOD schema.

    Plausible: the stock header (names of up to 16 bytes, 100 entries to a block), names of
    the stock characters, unique without case. Structural: any key, stamp and id, header sizes
    up to ``max_name`` and ``max_per_block`` (so that the directory of a few entries spans
    several blocks), names of any bytes a file name may hold.
    """
    for knob, value in (("entries", max_entries), ("data", max_data), ("name", max_name), ("per_block", max_per_block)):
        if not isinstance(value, int) or isinstance(value, bool) or value < (0 if knob in ("entries", "data") else 1):
            raise ValueError(f"max_{knob} must be an int >= {0 if knob in ('entries', 'data') else 1}, got {value!r}")
    sizes = Sizes(knobs={"entries": max_entries, "data": max_data, "name": max_name, "block": max_per_block},
                  items=max_entries, name=max_name)
    return from_schema(ARCHIVE, plausible=plausible, sizes=sizes)


def archive_files(plausible: bool = True, **knobs: int) -> st.SearchStrategy[bytes]:
    """The bytes of archives: :func:`archives` with the same arguments, built."""
    return archives(plausible, **knobs).map(lambda archive: build_with(ARCHIVE, archive))
