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

from typing import Any, Callable, Hashable, TypeVar

from hypothesis import HealthCheck, Phase, Verbosity, given, seed as _seed, settings
from hypothesis import strategies as st

from ..codec import build, build_with
from ..format.model import Sod
from ..format.schema import SOD
from ..format.archive import ARCHIVE
from ..format.meshtables import derive_tables
from .drawarrays import DEFAULT_SIZES, Sizes
from .drawer import from_schema

__all__ = ["sods", "sod_files", "archives", "archive_files", "from_schema", "seeded_examples", "Sizes", "DEFAULT_SIZES"]


T = TypeVar("T")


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
