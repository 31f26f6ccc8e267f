"""ODF files: the reader on made-up files and the stock ones (read from the stock archive), and
``sod check --odf``: each check on models made here, the stock ODFs against the corpus (exact
lists), and faults planted in a copy of a stock ODF."""

from __future__ import annotations

import collections
import json
import re
from pathlib import Path

import pytest

import sodschema
from conftest import corpus_root
from sodschema import Node, NodeType, Sod
from sodschema.base.errors import SodError
from sodschema.cli import main
from sodschema.game import zfsarchives
from sodschema.game.modcheck import (CODES, KNOWN_KEYS, OdfFinding, file_facts, known_spelling, model_index,
                                  odf_findings)
from sodschema.game.odf import Places, Source, odf_name, parse_odf, resolve
from sodschema.game.spr import load_tables

# --------------------------------------------------------------------------------------------
# the reader, on made-up files


def test_statements_comments_and_continuations():
    odf = parse_odf(b'// a comment\r\nunitName = "Galaxy Class"  // trailing\r\n'
                    b'possibleCraftNames = \r\n\t"USS A" "USS B"\r\n\t"USS C"\r\n\r\n'
                    b'link = "http://x"\r\nlightColor = 0.0 1.0 0.0\r\n', "x.odf")
    assert odf.problems == []
    keys = {s.key: s for s in odf.settings}
    assert keys["unitName"].value.words == ("Galaxy Class",) and keys["unitName"].line == 2
    names = keys["possibleCraftNames"]
    assert names.value.words == ("USS A", "USS B", "USS C") and names.line == 3
    assert keys["link"].value.words == ("http://x",)          # // inside quotes is no comment
    assert keys["lightColor"].value.words == ("0.0", "1.0", "0.0") and keys["lightColor"].value.quoted == (False,) * 3
    assert names.value.text == '"USS A" "USS B" "USS C"'


def test_a_blank_or_comment_line_ends_a_value():
    odf = parse_odf('names = "a"\n\n"b"\nother = "c"\n// note\n"d"\n', "x.odf")
    assert [s.value.words for s in odf.settings] == [("a",), ("c",)]
    assert [(p.line, p.kind) for p in odf.problems] == [(3, "syntax"), (6, "syntax")]
    assert "no value before it to continue" in odf.problems[0].reason


def test_floats_with_an_f_and_other_numbers():
    odf = parse_odf("a = 0.25f\nb = 1.0F\nc = 10;\nd = -.5\ne = 3e2f\nf = hp01\ng = 1 2\nh =\n")
    numbers = {s.key: s.value.number() for s in odf.settings}
    assert numbers == {"a": 0.25, "b": 1.0, "c": None, "d": -0.5, "e": 300.0, "f": None, "g": None, "h": None}


def test_line_ends_and_latin1():
    # CR LF, LF and a lone CR end lines; \x85 (NEL in Unicode) and \x92 are characters of a name
    odf = parse_odf(b'a = "O\x92Toole"\r\nb = "x\x85y"\nc = 1\rd = 2', "x.odf")
    assert [(s.key, s.value.words, s.line) for s in odf.settings] == [
        ("a", ("O\x92Toole",), 1), ("b", ("x\x85y",), 2), ("c", ("1",), 3), ("d", ("2",), 4)]


def test_keys_without_case_and_the_first_copy_counts():
    odf = parse_odf('weaponHardpoints1 = "hp01"\nweaponhardpoints1 = "hp02"\nWEAPONHARDPOINTS1 = "hp01"\n', "x.odf")
    assert odf.own["weaponhardpoints1"].value.words == ("hp01",)
    [duplicate] = odf.problems  # the third copy is the first's value: nothing is lost
    assert (duplicate.kind, duplicate.line, duplicate.key) == ("duplicate", 2, "weaponhardpoints1")
    assert "first at line 1" in duplicate.reason


def test_sections_and_bad_lines():
    odf = parse_odf('[GameObjectClass]\nbaseName = "sscr_1"\n[Broken\n= 5\nbad key = 1\n'
                    'q = "open\n#define X\n#include\n', "x.odf")
    assert odf.sections == [("GameObjectClass", 1)] and odf.settings[0].section == "GameObjectClass"
    assert [(p.line, p.reason.split(" (")[0]) for p in odf.problems] == [
        (3, "a section header is [Name]"),
        (4, "a statement is key = value, and the key is one word"),
        (5, "a statement is key = value, and the key is one word"),
        (6, "a quote is not closed on this line"),
        (7, "a line starting with # that is not an #include"),
        (8, "#include takes one file name"),
    ]
    assert [s.key for s in odf.settings] == ["baseName", "q"]  # the open quote reads to the line end
    assert parse_odf(b"a = 1\x00").problems[0].reason == "not a text file (holds NUL bytes)"


def write(folder: Path, files: dict[str, str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_bytes(text.replace("\n", "\r\n").encode("latin-1"))
    return folder


def test_a_files_own_key_counts_before_its_includes_wherever_the_include_stands(tmp_path):
    folder = write(tmp_path / "odf", {
        "ship.odf": 'maxHealth = 700\n#include "CLASS.ODF"\n',   # the include after the key, in another case
        "Class.odf": '#include "craft.odf"\nmaxHealth = 500\nbuildTime = 80\n',
        "craft.odf": 'buildTime = 10\nshieldDelay = 3.0f\n',
    })
    odf = resolve(Places([folder]), "Ship")
    assert [f.source.name for f in odf.chain] == ["ship.odf", "Class.odf", "craft.odf"]
    assert {k: (s.value.first, s.source.name, s.line) for k, s in odf.values.items()} == {
        "maxhealth": ("700", "ship.odf", 1), "buildtime": ("80", "Class.odf", 3), "shielddelay": ("3.0f", "craft.odf", 2)}
    assert odf.get("SHIELDDELAY").where() == f"{folder / 'craft.odf'} line 2" and odf.problems == []


def test_missing_includes_and_cycles_are_problems_at_their_line(tmp_path):
    folder = write(tmp_path / "odf", {
        "a.odf": '#include "b.odf"\n#include "gone.odf"\nx = 1\n',
        "b.odf": '#include "c.odf"\n',
        "c.odf": '\n#include "A.odf"\n',
        "self.odf": '#include "self"\n',
    })
    places = Places([folder])
    odf = resolve(places, "a.odf")
    assert [(p.kind, p.source.name, p.line) for p in odf.problems] == [("cycle", "c.odf", 2), ("include", "a.odf", 2)]
    assert "a.odf -> b.odf -> c.odf -> a.odf" in odf.problems[0].reason and odf.get("x") is not None
    assert [(p.kind, p.line) for p in resolve(places, "self").problems] == [("cycle", 1)]
    assert resolve(places, "nothing") is None


def test_includes_through_an_archive_and_a_mod_folder_before_it(tmp_path):
    stock = write(tmp_path / "stock", {
        "craft.odf": 'shieldDelay = 3.0f\n',
        "battle.odf": '#include "craft.odf"\nclassLabel = "wingman"\n',
        "fship.odf": '#include "Battle.odf"\nweapon1 = "phaser"\n',
    })
    archive = tmp_path / "assets.zfs"
    zfsarchives.save(zfsarchives.from_files(sorted(stock.iterdir()), key=0x9466279B), archive)
    assert b"shieldDelay" not in archive.read_bytes()  # enciphered
    mod = write(tmp_path / "mod", {"CRAFT.odf": 'shieldDelay = 9.0f\n'})
    places = Places([mod, archive])
    odf = resolve(places, "fship")
    assert [str(f.source) for f in odf.chain] == [f"{archive}(fship.odf)", f"{archive}(battle.odf)", str(mod / "CRAFT.odf")]
    delay = odf.get("shielddelay")
    assert (delay.value.number(), delay.source.archive, delay.source.path) == (9.0, None, mod / "CRAFT.odf")
    assert odf.get("classlabel").source == Source("battle.odf", archive)
    assert places.names() == ["craft.odf", "battle.odf", "fship.odf"]  # by place, then by name
    assert places.names([1]) == ["battle.odf", "fship.odf"]


def test_places_that_cannot_be_used(tmp_path):
    with pytest.raises(FileNotFoundError):
        Places([tmp_path / "nowhere"])
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ValueError):
        Places([tmp_path / "notes.txt"])
    (tmp_path / "broken.zfs").write_bytes(b"ZFSF" + bytes(10))
    with pytest.raises(SodError) as caught:
        Places([tmp_path / "broken.zfs"])
    assert "broken.zfs" in str(caught.value)


def test_reference_names():
    assert odf_name("fbphas") == "fbphas.odf" and odf_name("BConst.ODF") == "bconst.odf"
    assert odf_name("odf\\x.odf") == "x.odf"


# --------------------------------------------------------------------------------------------
# the stock ODFs


def stock_archive() -> Path:
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    for sub in ("archives/armada1/assets.zfs", "armada1", "sprites/armada1"):
        if not (root / sub).exists():
            pytest.fail(f"{root / sub} is missing")
    return root / "archives" / "armada1" / "assets.zfs"


@pytest.fixture(scope="module")
def stock_places() -> Places:
    return Places([stock_archive()])


def test_the_stock_odfs_as_the_issue_counts_them(stock_places):
    names = stock_places.names()
    files = [stock_places.read(n) for n in names]
    assert len(names) == 489
    assert sum(bool(f.includes) for f in files) == 284 and sum(bool(f.sections) for f in files) == 48
    spellings = {s.key for f in files for s in f.settings if s.key.lower() == "weaponhardpoints1"}
    assert spellings == {"weaponHardpoints1", "weaponhardpoints1"}
    # every problem of the stock files, each checked by hand in the text
    problems = sorted((p.source.name, p.line, p.kind, p.key) for f in files for p in f.problems)
    assert problems == [
        ("cbltphot.odf", 40, "duplicate", "Radius"), ("cbltphot.odf", 46, "duplicate", "spriteDuration"),
        ("shieldi.odf", 4, "syntax", ""),          # '/energy cost per second': one slash
        ("special.odf", 63, "syntax", ""),         # eventAttack = "SpecialAttack"t"
        ("zkahless.odf", 206, "duplicate", "soundThrust"),
    ]
    for name in names:
        assert not [p for p in resolve(stock_places, name).problems if p.kind in ("include", "cycle")]
    # what docs/game-data.md says of the order: every include stands before any setting of its
    # file, and 565 keys of a file are set with another value in the file it includes
    assert not [f for f in files for _, line, _ in f.includes if any(s.line < line for s in f.settings)]
    overriding = [(f.source.name, key) for f in files for included, _, _ in f.includes
                  for key, setting in f.own.items()
                  if key in (parent := stock_places.read(odf_name(included))).own and parent.own[key].value != setting.value]
    assert len(overriding) == 565 and ("fgalaxy.odf", "eventselect") in overriding


def test_a_stock_ship_read_as_the_game_reads_it(stock_places):
    odf = resolve(stock_places, "FGALAXY")
    archive = stock_archive()
    assert [f.source.name for f in odf.chain] == ["fgalaxy.odf", "battle.odf", "craft.odf"]
    hardpoints = odf.get("weaponhardpoints1")
    assert hardpoints.value.words == tuple(f"hp{n}" for n in range(15, 25))  # continued on the next line
    assert hardpoints.where() == f"{archive}(fgalaxy.odf) line 54"
    assert odf.get("weapon1").value.words == ("fbphas",)
    names = odf.get("possibleCraftNames").value.words
    assert len(names) == 19 and names[0] == "USS Odyssey" and names[-1] == "USS Vindictive"
    delay = odf.get("shieldDelay")
    assert (delay.source, delay.line, delay.value.number()) == (Source("craft.odf", archive), 4, 3.0)
    assert odf.get("weaponYellow").value.number() == 1.0  # 1.0f
    # the ship's own event names win over battle.odf's, which it includes first
    select = odf.get("eventSelect")
    assert (select.value.words, select.source.name) == (("Cruiser1Select",), "fgalaxy.odf")
    assert stock_places.read("battle.odf").own["eventselect"].value.words == ("BattleSelect",)
    klingon = stock_places.read("kbattle.odf")
    assert any("\x92" in w for s in klingon.settings for w in s.value.words)  # latin-1 names kept


# --------------------------------------------------------------------------------------------
# the check, on models made here


def model(*names: str) -> Sod:
    nodes = [Node(name="root"), Node(name="hardpoints", parent="root")]
    nodes += [Node(name=n, parent="hardpoints") for n in names]
    nodes.append(Node(node_type=NodeType.SPRITE, name="redstrobe_01", parent="root"))
    return Sod(nodes=nodes)


SPRITES = "sprite_table\nwphoton wphoton 0 0 32 32\n"


def odf_check(tmp_path: Path, files: dict[str, str], models: dict[str, Sod], sprites: str | None = SPRITES,
              where: str = "odf"):
    folder = write(tmp_path / where, files)
    facts = {Path(f"{name}.sod"): file_facts(sod, validated=False) for name, sod in models.items()}
    tables = None
    if sprites is not None:
        (tmp_path / "spr").mkdir(exist_ok=True)
        (tmp_path / "spr" / "weapon.spr").write_text(sprites)
        tables = load_tables([tmp_path / "spr"])
    places = Places([folder])
    found = odf_findings(places, places.names(), model_index(facts), tables)
    return {source.name: [(f.code, f.path, f.key, f.value) for f in findings] for source, findings in found.items()}


def test_hardpoints_are_nodes_of_the_model(tmp_path):
    found = odf_check(tmp_path, {
        "ship.odf": 'weapon1 = "torp"\nweaponHardpoints1 = "hp01" "hp9"\n\t"HP02"\n'
                    'buildHardpoint = "hp01 "\nhullTargetHardpoints = "hp 01"\n',
        "torp.odf": 'shotGeometry = "wtorp.sod"\nSprite = "wphoton"\nwpnReticle = "gone"\n',
    }, {"SHIP": model("hp01", "hp02"), "Wtorp": model()})
    assert found == {
        "ship.odf": [("X761", "line 2", "weaponHardpoints1", "hp9"),
                     ("X766", "line 2", "weaponHardpoints1", "HP02"),
                     ("X762", "line 4", "buildHardpoint", "hp01 "),
                     ("X762", "line 5", "hullTargetHardpoints", "hp 01")],
        "torp.odf": [("X772", "line 3", "wpnReticle", "gone")],
    }


def test_inherited_keys_are_checked_against_each_including_units_model(tmp_path):
    files = {"const.odf": 'workerBeeHardpoints = "bot1" "bot2"\n',
             "fconst.odf": '#include "const.odf"\n', "kconst.odf": '#include "const.odf"\n'}
    places_found = odf_check(tmp_path, files, {"fconst": model("bot1", "bot2"), "kconst": model("bot1")})
    assert places_found == {
        "const.odf": [("X765", "", "", "const")],
        "fconst.odf": [],
        "kconst.odf": [("X761", "line 1", "workerBeeHardpoints", "bot2")],
    }


def test_model_not_found_base_name_and_shot_geometry(tmp_path):
    found = odf_check(tmp_path, {
        "ktoral.odf": 'baseName = "kbattle"\nhullTargetHardpoints = "hp01"\n',
        "lone.odf": 'podHardpoints = "pod01"\n',
        "mine.odf": 'shotGeometry = "Wgone.sod"\n',
        "race.odf": 'unitName = "nothing to look up"\n',
    }, {"KBattle": model("hp01")})
    assert found == {"ktoral.odf": [], "lone.odf": [("X765", "", "", "lone")],
                     "mine.odf": [("X765", "line 1", "shotGeometry", "Wgone.sod")], "race.odf": []}


def test_weapons_need_their_hardpoints_and_misspelt_keys_are_named(tmp_path):
    found = odf_check(tmp_path, {
        "ship.odf": 'weapon1 = "torp"\nweaponHardpoints1 = "hp01"\nweapon2 = "torp"\nweaponHardpoint2 = "hp01"\n'
                    'weapon3 = "torp"\nweaponHardpoints3 =\nordNam = "torp"\nweapon4 =\n',
        "torp.odf": 'ordName = "torpo"\nSprite = "WPHOTON"\n',
    }, {"ship": model("hp01")})
    assert found == {
        "ship.odf": [("X764", "line 4", "weaponHardpoint2", '"hp01"'), ("X764", "line 7", "ordNam", '"torp"'),
                     ("X763", "line 3", "weapon2", '"torp"'), ("X763", "line 5", "weapon3", '"torp"')],
        "torp.odf": [("X771", "line 1", "ordName", "torpo")],
    }
    assert known_spelling("weaponhardpoint7") == "weaponHardpoints7" and known_spelling("basename") is None
    assert known_spelling("weapon9") is None and known_spelling("spirte") == "Sprite"
    assert known_spelling("avoidanceClass") is None  # not a key this check reads


def test_references_sprite_tables_and_problems(tmp_path):
    found = odf_check(tmp_path, {
        "fed.odf": 'interfaceSprites = "gui_federation.spr"\nbuildItem1 = "fship.odf" "gone"\n'
                   '#include "missing.odf"\n/oops\nx = 1\nx = 2\n',
        "fship.odf": 'physicsFile = "FED.ODF"\n',
    }, {})
    assert found == {
        "fed.odf": [("X773", "line 1", "interfaceSprites", "gui_federation.spr"),
                    ("X771", "line 2", "buildItem1", "gone"), ("X752", "line 3", "missing.odf", '#include "missing.odf"'),
                    ("X751", "line 4", "", "/oops"), ("X754", "line 6", "x", "x = 2")],
        "fship.odf": [],
    }
    # sprite names are not checked without sprite tables
    assert odf_check(tmp_path, {"fed.odf": 'Sprite = "x"\ninterfaceSprites = "y.spr"\n'}, {}, None,
                     "other") == {"fed.odf": []}


def test_codes_follow_the_scheme_and_findings_carry_their_line():
    assert {c for c in CODES if c.startswith(("X75", "X76", "X77"))} == {
        "X751", "X752", "X753", "X754", "X761", "X762", "X763", "X764", "X765", "X766", "X771", "X772", "X773"}
    assert "weaponHardpoints#" in KNOWN_KEYS and "shotGeometry" in KNOWN_KEYS
    finding = OdfFinding("error", "X761", "m", "line 3", "x.odf", "a.zfs", "buildHardpoint", "hp01")
    assert finding.to_dict() == {"severity": "error", "code": "X761", "message": "m", "path": "line 3",
                                 "file": "x.odf", "archive": "a.zfs", "key": "buildHardpoint", "value": "hp01"}


# --------------------------------------------------------------------------------------------
# the stock ODFs against the corpus


# Worked out apart from the check, from the decrypted text of the stock ODFs and the node names
# of the corpus files (a regular-expression scan of each key, not this reader): every hardpoint
# name of a stock ODF whose model the corpus holds is a node of it but these, and the stock
# lines below are the only ones of their kind.
STOCK_FINDINGS = sorted([
    ("cbltphot.odf", "X754", "line 40", "Radius", "Radius = 5.0"),
    ("cbltphot.odf", "X754", "line 46", "spriteDuration", "spriteDuration = 1.0"),
    ("dchant.odf", "X772", "line 38", "Sprite", "wcover"),              # weapon.spr has wcoverpart only
    ("gripple.odf", "X771", "line 2", "ordName", "ripple"),             # there is gripple.odf, no ripple.odf
    ("rresear2.odf", "X762", "line 62", "weaponsTargetHardpoints", " hp26"),
    ("rspecial.odf", "X764", "line 63", "weaponHardpoint4", '"hp01" "hp06"'),
    ("rspecial.odf", "X763", "line 62", "weapon4", '"gpcloak"'),         # its hardpoints are under the misspelt key
    ("shieldi.odf", "X751", "line 4", "", "/energy cost per second"),
    ("special.odf", "X751", "line 63", "", 'eventAttack = "SpecialAttack"t"'),
    ("zcarddes.odf", "X761", "line 49", "weaponHardpoints1", "hp09"),
    ("zcarddes.odf", "X761", "line 53", "weaponHardpoints2", "hp09"),
    ("zclonfac.odf", "X761", "line 82", "buildHardpoint", "build"),
    ("zkahless.odf", "X754", "line 206", "soundThrust", 'soundThrust = "avslfe6.wav"'),
    ("zneubase.odf", "X761", "line 52", "buildHardpoint", "build"),
] + [(f"{name}.odf", "X772", f"line {line}", "wpnReticle", "gblast") for name, line in (   # in no stock table
    ("gbholeg", 34), ("gcbreach", 38), ("gdchant", 39), ("gholoemt", 38), ("gmyotron", 46), ("gposijam", 38),
    ("grfield", 38), ("gripple", 28), ("grwave", 34), ("gwcover", 41))], key=lambda finding: finding[0])
# the ODFs that name hardpoints (themselves or through an include) or a baseName, whose model the
# corpus does not hold (it holds 177 of the stock SOD files): "model not found", as info
STOCK_MODELS_NOT_FOUND = {
    "aster": "sscr_1", "asteroid": "sscr_1", "bbase": "bbase", "bcruise1": "bcruise1", "bcruise2": "bcruise2",
    "bomega": "bomega", "bscout": "bscout", "bsensor": "bsensor", "bsuperbl": "bsuperbl", "bturret": "bturret",
    "bturret2": "bturret2", "byard": "byard", "byard2": "byard2", "const": "const", "f6bsuper": "bsuperbl",
    "favenger": "favenger", "ffreight": "ffreight", "fprem": "fprem", "fscout": "fscout", "fsensor": "fsensor",
    "fspecial": "fspecial", "fturret2": "fturret2", "fyard": "fyard", "fyard2": "fyard2", "kbattle": "kbattle",
    "kmartok": "kbattle", "kscout": "kscout", "ktoral": "kbattle", "mafield": "sscr_1", "momega": "momega",
    "mwrmhole": "Mwormh", "rbase": "rbase", "rbattle": "rbattle", "rdestroy": "rdestroy", "romegaon": "romegaon",
    "rresear": "rresear", "rsela": "rbattle", "rturret2": "rturret2", "zentity": "zentity",
    "zferengi": "zferengi", "zferscav": "zferengi", "zjemdest": "zjemdest",
}


@pytest.fixture(scope="module")
def stock_odf_check():
    import contextlib
    import io

    archive = stock_archive()
    root = corpus_root()
    buffer, errors = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(errors):
        status = main(["check", str(root / "armada1"), str(root / "fleetops"), "--odf", str(archive),
                       "--sprites", str(root / "sprites" / "armada1"), "--json", "-j", "2"])
    document = json.loads(buffer.getvalue())
    odfs = [e for e in document["files"] if e.get("version") is None and "(" in e["file"]]
    return status, odfs, archive


def test_stock_odfs_against_the_corpus_exactly(stock_odf_check):
    _, odfs, archive = stock_odf_check
    assert len(odfs) == 489 and all(e["file"].startswith(f"{archive}(") for e in odfs)
    found = [(f["file"], f["code"], f["path"], f["key"], f["value"]) for e in odfs for f in e["findings"]
             if f["code"] != "X765"]
    assert found == STOCK_FINDINGS
    assert all(f["archive"] == str(archive) for e in odfs for f in e["findings"])
    not_found = {e["file"][len(str(archive)) + 1:-len(".odf)")]: f["value"]
                 for e in odfs for f in e["findings"] if f["code"] == "X765"}
    assert not_found == STOCK_MODELS_NOT_FOUND
    counts = collections.Counter(f["code"] for e in odfs for f in e["findings"])
    assert dict(sorted(counts.items())) == {"X751": 2, "X754": 3, "X761": 4, "X762": 1, "X763": 1, "X764": 1,
                                           "X765": 42, "X771": 1, "X772": 11}


def test_the_models_not_found_are_truly_not_in_the_corpus(stock_odf_check):
    _, odfs, _ = stock_odf_check
    root = corpus_root()
    stems = {p.stem.lower() for sub in ("armada1", "fleetops") for p in (root / sub).iterdir()}
    values = [f["value"] for e in odfs for f in e["findings"] if f["code"] == "X765"]
    assert values and not [v for v in values if v.lower() in stems]
    # and every hardpoint finding's model is one the corpus holds, the name truly no node of it
    for entry in odfs:
        for f in entry["findings"]:
            if f["code"] == "X761":
                stem = re.search(r"of the model (\S+):", f["message"]).group(1)
                [path] = [p for p in (root / "armada1").iterdir() if p.stem.lower() == stem.lower()]
                assert f["value"] not in {n.name for n in sodschema.load(path).nodes}


# --------------------------------------------------------------------------------------------
# faults planted in a copy of a stock ODF


def test_planted_faults_in_a_mod_over_the_stock_archive(tmp_path, capsys):
    archive = stock_archive()
    root = corpus_root()
    text = zfsarchives.load(archive).get("fgalaxy.odf").data.decode("latin-1")
    assert text.count('"hp15"') == 1 and text.count('"hp16"') == 1 and 'ordName' not in text
    planted = (text.replace('"hp15"', '"hp99"')                                   # a hardpoint renamed
                   .replace('"hp16"', '"hp16 "')                                  # a space in the quotes
                   .replace("weaponHardpoints2 =", "weaponHardpints2 =")          # a misspelt key
                   .replace('weapon2 = "fbphot"', 'weapon2 = "fbphotx"')          # a weapon ODF that is not there
                   .replace('#include "battle.odf"', '#include "battle.odf"\r\n#include "batle.odf"'))
    mod = tmp_path / "mod"
    mod.mkdir()
    (mod / "FGalaxy.odf").write_bytes(planted.encode("latin-1"))
    line = {needle: next(n for n, text in enumerate(planted.splitlines(), 1) if needle in text)
            for needle in ("hp99", "weaponHardpints2", "fbphotx", "batle.odf")}
    status = main(["check", str(root / "armada1" / "Fgalaxy.SOD"), "--odf", str(mod), "--base", str(archive), "--json"])
    document = json.loads(capsys.readouterr().out)
    [entry] = [e for e in document["files"] if e["file"].endswith(".odf")]  # the stock ODFs get no findings
    assert entry["file"] == str(mod / "FGalaxy.odf") and status == 1
    assert [(f["code"], f["path"], f["key"], f["value"]) for f in entry["findings"]] == [
        ("X752", f"line {line['batle.odf']}", "batle.odf", '#include "batle.odf"'),
        ("X771", f"line {line['fbphotx']}", "weapon2", "fbphotx"),
        ("X764", f"line {line['weaponHardpints2']}", "weaponHardpints2", '"hp06" "hp08" "hp27"'),
        ("X763", f"line {line['fbphotx']}", "weapon2", '"fbphotx"'),
        ("X761", f"line {line['hp99']}", "weaponHardpoints1", "hp99"),
        ("X762", f"line {line['hp99']}", "weaponHardpoints1", "hp16 "),
    ]
    assert all(f["file"] == str(mod / "FGalaxy.odf") and f["archive"] is None for f in entry["findings"])
    # the unchanged stock ODF over the same model: nothing
    assert main(["check", str(root / "armada1" / "Fgalaxy.SOD"), "--odf", str(archive), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    [stock] = [e for e in document["files"] if e["file"].endswith("(fgalaxy.odf)")]
    assert stock["findings"] == []


def test_the_command_refuses_places_it_cannot_use(tmp_path, capsys):
    sod = tmp_path / "ship.sod"
    sodschema.save(model("hp01"), sod)
    assert main(["check", str(sod), "--odf", str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["check", str(sod), "--odf", str(tmp_path / "empty")]) == 2
    assert "no .odf files there" in capsys.readouterr().err
    (tmp_path / "bad.zfs").write_bytes(b"ZFSF")
    assert main(["check", str(sod), "--odf", str(tmp_path / "bad.zfs")]) == 1
    assert "bad.zfs" in capsys.readouterr().err
    write(tmp_path / "odf", {"ship.odf": 'weaponHardpoints1 = "hp01" "hp02"\n'})
    assert main(["check", str(sod), "--odf", str(tmp_path / "odf"), "--odf", str(tmp_path / "empty")]) == 1
    out = capsys.readouterr().out
    assert f"{tmp_path / 'odf' / 'ship.odf'}: error X761 line 1: weaponHardpoints1 names 'hp02'" in out


def test_the_benchmark_runs_and_reports_the_target():
    """bench/odf.py --quick as a smoke test: it runs and reports; no time is asserted."""
    import os
    import subprocess
    import sys

    stock_archive()
    top = Path(__file__).resolve().parent.parent
    run = subprocess.run([sys.executable, str(top / "bench" / "odf.py"), "--quick"], capture_output=True,
                         text=True, cwd=top, timeout=600, env=dict(os.environ))
    assert run.returncode == 0, run.stderr[-3000:]
    for line in ("sod check --odf (-j 1)", "sod check, no --odf (-j 1)", "with / without --odf", "target:"):
        assert line in run.stdout
    assert int(run.stdout.split("ODFs checked", 1)[1].split()[0]) == 489
    assert int(run.stdout.split("their findings", 1)[1].split()[0]) == 66


# --------------------------------------------------------------------------------------------
# hostile input


from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_PIECES = st.sampled_from(['#include "a.odf"', '#include "b"', "#include", '"x" "y', "[S]", "[", "k = 1",
                           'weaponHardpoints1 = "hp01 "', "= 2", "//c", "\t\"c\"", "a = \"//\"", "\x00", "\x92"])


@given(st.lists(st.one_of(_PIECES, st.text(max_size=12)), max_size=12), st.binary(max_size=64))
def test_any_text_reads_without_an_exception(pieces, junk):
    text = "\r\n".join(pieces)
    for data in (text.encode("latin-1", "replace"), junk, text.encode("utf-8")):
        odf = parse_odf(data, "a.odf")
        assert all(p.line >= 0 and p.reason for p in odf.problems)


def test_a_long_chain_of_includes_and_files_including_each_other(tmp_path):
    files = {f"f{n}.odf": f'#include "f{n + 1}.odf"\nk{n} = {n}\n' for n in range(3000)}
    files["f3000.odf"] = '#include "f0.odf"\n'
    folder = write(tmp_path / "odf", files)
    odf = resolve(Places([folder]), "f0")
    assert len(odf.chain) == 3001 and odf.get("k2999").value.first == "2999"
    [cycle] = odf.problems
    assert cycle.kind == "cycle" and cycle.source.name == "f3000.odf" and cycle.reason.endswith("f0.odf; not followed")


def test_a_base_folder_lends_its_odfs_and_models_and_gets_no_findings(tmp_path, capsys):
    game = write(tmp_path / "game", {"battle.odf": 'buildHardpoint = "build"\n\nbad line\n'})  # X751, unreported
    sodschema.save(model("hp01"), game / "Stock.sod")
    mod = write(tmp_path / "mod", {"ship.odf": '#include "BATTLE.odf"\nbaseName = "stock"\n'
                                                'weaponHardpoints1 = "hp01"\n'})
    sod = tmp_path / "own.sod"
    sodschema.save(model(), sod)
    assert main(["check", str(sod), "--odf", str(mod), "--base", str(game), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    odfs = [e for e in document["files"] if e["file"].endswith(".odf")]
    assert [(e["file"], [(f["code"], f["file"], f["path"], f["value"]) for f in e["findings"]]) for e in odfs] == [
        (str(mod / "ship.odf"), [("X761", str(game / "battle.odf"), "line 1", "build")])]
    assert "inherit" not in odfs[0]["findings"][0]["message"]
    assert "(set in battle.odf line 1, which ship.odf includes)" in odfs[0]["findings"][0]["message"]
