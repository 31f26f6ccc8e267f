"""The .spr reader: every statement kind, bad lines with their numbers, includes, the stock tables."""

from __future__ import annotations

import textwrap

import pytest

from conftest import corpus_root
from sodschema.game.spr import load_tables, parse_spr

GOOD = textwrap.dedent("""\
    sprite_table

    # a comment line
    @reference=64
    @referenceWidth=128
    @referenceHeight=32
    @tmaterial=additive   # a comment after a statement
    @skip=(0,0,0)
    @include other.SPR

    Ballflare   xlite1   0  0  32  32
    Cursor      curs     0  0  32  32  @anim=cursor4x1 @cursor @origin=(16,16)

    @animation strobe
    draw 4 2.0 step
    @keyframes
    0.0  1
    0.1  0

    @animation fade
    colour 2 3.0 linear
    0.0  (1,1,1)
    3.0  (0,0,0)

    @animation flip
    offset 16 4.0 step
    @auto=square
    @keyframes

    @sprite_node RedStrobe Ballflare strobe (.5,.5) (1,.8,0) billboard
    @sprite_node whitestrobe Ballflare strobe (.5,.5) (1,1,1) //billboard

    @emitter Plasma
    type=spray
    sprite=redstrobe    # the sprite node
    @end_emitter
    """)


def test_every_statement_kind_reads_without_problems():
    table = parse_spr(GOOD, "good.spr")
    assert table.problems == []
    assert table.sprite_nodes == {"redstrobe": 30, "whitestrobe": 31}
    assert table.emitters == {"plasma": 33}
    assert table.sprites == {"ballflare": 11, "cursor": 12}
    assert table.animations == {"strobe": 14, "fade": 20, "flip": 25}
    assert [(name, line) for name, line, _ in table.includes] == [("other.SPR", 9)]


@pytest.mark.parametrize("text, line, words", [
    ("@reference=64\n", 1, "begins with the line 'sprite_table'"),
    ("", 0, "empty"),
    ("sprite_table\n@sprite_node lonely\n", 2, "@sprite_node NAME SPRITE"),
    ("sprite_table\n@sprite_node a b c (1) (1,1,1\n", 2, "unbalanced parentheses"),
    ("sprite_table\n@emitter e\ntype=spray\n", 2, "@emitter without @end_emitter"),
    ("sprite_table\n@emitter e\ntype=spray\n@emitter f\n@end_emitter\n", 2, "@emitter without @end_emitter"),
    ("sprite_table\n@emitter e\ntype spray\n@end_emitter\n", 3, "one key=value"),
    ("sprite_table\n\n@end_emitter\n", 3, "@end_emitter without @emitter"),
    ("sprite_table\n@animation a\n@keyframes\n0 1\n", 3, "FIELD KEYS LENGTH"),
    ("sprite_table\n@animation a\ncolour x 1 linear\n", 3, "FIELD KEYS LENGTH"),
    ("sprite_table\n@animation\n", 2, "takes one name"),
    ("sprite_table\n@reference=big\n", 2, "whole number"),
    ("sprite_table\n@colour=red\n", 2, "unknown setting @colour"),
    ("sprite_table\n@frobnicate now\n", 2, "unknown statement"),
    ("sprite_table\nsprite file 0 0 32\n", 2, "not a statement"),
    ("sprite_table\nsprite file 0 0 32 x\n", 2, "not a statement"),
    ("sprite_table\nsprite file 0 0 32 32 extra\n", 2, "not a statement"),
    ("sprite_table\n@animation a\ncolour 2 1 linear\n0 (1,1,1)\n1 (0,0,0)\nstray words here\n", 6, "not a statement"),
], ids=["no-header", "empty", "short-node", "unbalanced", "open-emitter", "emitter-in-emitter", "emitter-line",
        "stray-end", "no-field-line", "bad-field-line", "nameless", "reference", "setting", "statement",
        "short-sprite", "sprite-number", "sprite-option", "after-keyframes"])
def test_a_bad_line_is_reported_with_its_number(text, line, words):
    problems = parse_spr(text, "bad.spr").problems
    assert len(problems) == 1, problems
    assert problems[0].line == line and words in problems[0].reason, problems[0]


def test_reading_goes_on_after_a_bad_line():
    table = parse_spr("sprite_table\n@sprite_node\n@sprite_node ok s a (1,1) (1,1,1)\n@emitter e\n@end_emitter\n")
    assert [p.line for p in table.problems] == [2]
    assert set(table.sprite_nodes) == {"ok"} and set(table.emitters) == {"e"}


def test_an_unbalanced_sprite_node_is_reported_and_still_defined():
    table = parse_spr("sprite_table\n@sprite_node redconst s const (.7,.7)) (1,.8,0)\n")
    assert "redconst" in table.sprite_nodes and [p.line for p in table.problems] == [2]


def test_includes_resolve_by_file_name_in_any_case(tmp_path):
    (tmp_path / "main.spr").write_text("sprite_table\n@include Sub.spr\n@include gone.spr\n")
    (tmp_path / "deep").mkdir()
    (tmp_path / "deep" / "SUB.SPR").write_text("sprite_table\n@sprite_node inner s a (1,1) (1,1,1)\n")
    (tmp_path / "notes.txt").write_text("not a table")
    tables = load_tables([tmp_path])
    assert sorted(t.path.name for t in tables.tables) == ["SUB.SPR", "main.spr"]
    assert tables.sprite_nodes == {"inner": tmp_path / "deep" / "SUB.SPR"}
    [problem] = tables.problems
    assert (problem.file.name, problem.line, problem.include) == ("main.spr", 3, "gone.spr")


def test_unreadable_tables_are_problems(tmp_path):
    (tmp_path / "binary.spr").write_bytes(b"sprite_table\x00\x01")
    tables = load_tables([tmp_path, tmp_path / "binary.spr", tmp_path / "missing.spr"])
    assert [(p.file.name, p.line) for p in tables.problems] == [("binary.spr", 0), ("missing.spr", 0)]
    assert "NUL" in tables.problems[0].reason and "cannot be read" in tables.problems[1].reason


def stock_tables():
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    folder = root / "sprites" / "armada1"
    if not folder.is_dir():
        pytest.fail(f"{folder} is missing")
    return load_tables([folder])


def test_the_stock_tables():
    tables = stock_tables()
    assert len(tables.tables) == 24
    # every @sprite_node and @emitter line of the stock tables (grep -c '^@sprite_node' ...)
    assert len(tables.sprite_nodes) == 183 and len(tables.emitters) == 28
    assert {"redstrobe", "borgore", "crewfre23", "asteroid6", "redconst"} <= set(tables.sprite_nodes)
    assert {"plasmamed", "steamxl", "swneb5", "chunk1_disabled"} <= set(tables.emitters)
    assert "worm" not in tables.emitters  # commented out in emitter.spr
    # the three stock lines with unbalanced parentheses, and nothing else; the includes resolve
    # (gui_global.spr's tex_anim_gui.spr is TEX_ANIM_gui.SPR)
    assert sorted((p.file.name, p.line) for p in tables.problems) == [
        ("asteroid.spr", 49), ("damage.spr", 75), ("lights.spr", 60)]
    assert all("unbalanced" in p.reason for p in tables.problems)


def test_a_table_given_as_a_file_reads_the_tables_it_includes_from_its_folder(tmp_path):
    (tmp_path / "sprites.spr").write_text("sprite_table\n@include lights.SPR\n@include ..\\gone.spr\n")
    (tmp_path / "Lights.spr").write_text("sprite_table\n@sprite_node redstrobe s a (1,1) (1,1,1)\n")
    (tmp_path / "unrelated.spr").write_text("sprite_table\n@sprite_node other s a (1,1) (1,1,1)\n")
    tables = load_tables([tmp_path / "sprites.spr"])
    assert [t.path.name for t in tables.tables] == ["sprites.spr", "Lights.spr"]
    assert set(tables.sprite_nodes) == {"redstrobe"}
    assert [(p.line, p.include) for p in tables.problems] == [(3, "..\\gone.spr")]
