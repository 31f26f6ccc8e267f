"""The names a writer makes: unique ignoring case, numbered as stock files number copies, cut
to the game's tools' limit."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from sodschema.semantics.nodenames import NAME_LIMIT, fit_name, unique_names


def test_repeats_take_numbered_suffixes_and_the_first_holder_keeps_its_name():
    names = ["Sphere16-FACES"] * 3 + ["root"]
    assert unique_names(names) == ["Sphere16-FACES", "Sphere16-FACES.1", "Sphere16-FACES.2", "root"]


def test_a_suffix_never_takes_a_name_that_a_later_node_holds():
    assert unique_names(["a", "a", "a.1"]) == ["a", "a.2", "a.1"]


def test_names_differing_only_in_case_are_one_name():
    assert unique_names(["Hull", "hull"]) == ["Hull", "hull.1"]


def test_long_names_are_cut_so_the_suffix_fits():
    long = "n" * 40
    out = unique_names([long, long])
    assert out == ["n" * NAME_LIMIT, "n" * (NAME_LIMIT - 2) + ".1"]


def test_a_separator_per_name_goes_before_its_number():
    out = unique_names(["redstrobe", "redstrobe", "hull", "hull"], separators=["_", "_", ".", "."])
    assert out == ["redstrobe", "redstrobe_1", "hull", "hull.1"]


def test_kept_names_stay_repeats_too_and_no_other_takes_one():
    out = unique_names(["strobe", "hull", "strobe", "strobe"], kept=[False, False, True, True])
    assert out == ["strobe.1", "hull", "strobe", "strobe"]


def test_empty_names_stay_empty():
    assert unique_names(["", ""]) == ["", ""]


def test_fit_name_leaves_short_names_alone():
    assert fit_name("engine") == "engine"


@given(st.lists(st.sampled_from(["a", "A", "a.1", "b" * 35, "b" * 29, "", "c.2"]), max_size=30))
def test_every_name_made_is_unique_and_within_the_limit(names):
    out = unique_names(names)
    made = [n.lower() for n in out if n]
    assert len(made) == len(set(made))
    assert all(len(n.encode("latin-1")) <= NAME_LIMIT for n in out)
    assert [bool(n) for n in out] == [bool(n) for n in names]
    unique = [n for n in names if n and len(n) <= NAME_LIMIT and [m.lower() for m in names].count(n.lower()) == 1]
    assert all(n in out for n in unique)
