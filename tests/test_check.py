"""sod check: each check on models made here, the stock data against the stock textures and
sprite tables (exact lists), and faults planted in copies of a stock ship."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

import sodschema
from conftest import corpus_files, corpus_root, need
from sodschema import LightingMaterial, Mesh, Node, NodeType, Sod, Texture, VertexLightingGroup
from sodschema.game.modcheck import CODES, FileFacts, Resources, check, file_facts, load_resources, sprite_key, table_findings
from sodschema.cli import main
from sodschema.game.spr import load_tables
from sodschema.semantics.checks import CODES as VALIDATE_CODES
from sodschema.semantics.checks import validate
from sodschema.semantics.scene import lighting_model
from sodschema.format.versions import SUPPORTED
from sodschema.semantics.versionconv import convert_version

TABLE = """sprite_table
@sprite_node redstrobe s strobe (.5,.5) (1,0,0) billboard
@sprite_node greenconst s const (.5,.5) (0,1,0)
@emitter plasmamed
type=spray
@end_emitter
"""


def tga_bytes(width: int = 2, height: int = 2) -> bytes:
    header = struct.pack("<BBBHHBHHHHBB", 0, 0, 2, 0, 0, 0, 0, 0, width, height, 24, 0)
    return header + bytes(width * height * 3)


def mesh(texture: str, material: str = "hull") -> Mesh:
    return Mesh(texture=texture, vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], texcoords=[[0, 0], [1, 0], [0, 1]],
                vertex_lighting_groups=[VertexLightingGroup(lighting_material=material, faces=[[[0, 0], [1, 1], [2, 2]]])])


def ship(*, hull: str = "Hulltex", diffuse=(0.8, 0.8, 0.8)) -> Sod:
    """A 1.8 ship: two meshes sharing a texture, lights, an emitter, hardpoints."""
    return Sod(
        lighting_materials=[LightingMaterial(name="hull", diffuse=list(diffuse)), LightingMaterial(name="glow")],
        nodes=[
            Node(name="root"),
            Node(node_type=NodeType.MESH, name="m_hull", parent="root", mesh=mesh(hull)),
            Node(node_type=NodeType.MESH, name="m_saucer", parent="root", mesh=mesh(hull.lower())),
            Node(node_type=NodeType.MESH, name="m_glow", parent="root", mesh=mesh("glowtex", "glow")),
            Node(name="lights", parent="root"),
            Node(node_type=NodeType.SPRITE, name="RedStrobe_01", parent="lights"),
            Node(node_type=NodeType.SPRITE, name="redstrobe_02", parent="lights"),
            Node(node_type=NodeType.SPRITE, name="greenconst", parent="lights"),
            Node(node_type=NodeType.EMITTER, name="plasmamed_1", parent="root", emitter="PlasmaMed"),
            Node(name="hardpoints", parent="root"),
            Node(name="hp01", parent="hardpoints"),
            Node(name="hp02", parent="hardpoints"),
        ],
    )


@pytest.fixture
def game(tmp_path) -> tuple[Path, Path]:
    """A texture folder (with ``HULLTEX.TGA`` and ``glowtex.tga``) and a sprite folder."""
    textures, sprites = tmp_path / "textures", tmp_path / "sprites"
    textures.mkdir()
    sprites.mkdir()
    (textures / "HULLTEX.TGA").write_bytes(tga_bytes())
    (textures / "glowtex.tga").write_bytes(tga_bytes())
    (sprites / "lights.spr").write_text(TABLE)
    return textures, sprites


def run_check(sods: dict[str, Sod], game, base: dict[str, Sod] | None = None):
    textures, sprites = game
    resources = load_resources([textures], [sprites])
    facts = {Path(name): file_facts(sod) for name, sod in sods.items()}
    base_facts = {Path(name): file_facts(sod, validated=False) for name, sod in (base or {}).items()}
    return check(facts, resources, base_facts)


def codes(findings) -> list[tuple[str, str]]:
    return [(f.code, f.path) for f in findings if f.code.startswith("X")]


def test_a_clean_ship_has_no_check_findings_and_keeps_validates(game):
    sod = ship()
    [findings] = run_check({"ship.sod": sod}, game).values()
    assert codes(findings) == []
    assert findings == validate(sod)  # validate's findings are included, unchanged


def test_codes_are_stable_and_distinct_from_validates():
    assert not set(CODES) & set(VALIDATE_CODES)
    assert {code: severity for code, (severity, _) in CODES.items()} == {
        "X701": "error", "X702": "error", "X711": "warning", "X712": "error",
        "X721": "warning", "X731": "warning", "X741": "warning", "X742": "warning",
        "X703": "warning", "X704": "warning", "X705": "warning", "X706": "error",
        "X751": "warning", "X752": "error", "X753": "error", "X754": "warning",
        "X761": "error", "X762": "error", "X763": "error", "X764": "warning", "X765": "info", "X766": "warning",
        "X771": "error", "X772": "warning", "X773": "warning"}


def test_a_missing_texture_is_reported_once_per_file_with_its_nodes(game):
    [findings] = run_check({"ship.sod": ship(hull="Hulltexx")}, game).values()
    [missing] = [f for f in findings if f.code == "X701"]
    assert missing.path == "nodes[1].mesh.texture" and missing.severity == "error"
    assert "'Hulltexx'" in missing.message and "2 nodes: 'm_hull', 'm_saucer'" in missing.message


def test_a_name_is_looked_up_as_written_since_the_game_adds_the_extension(game):
    [findings] = run_check({"ship.sod": ship(hull="hulltex.tga")}, game).values()
    assert [f.code for f in findings if f.code in ("M205", "X701")] == ["M205", "M205", "X701"]


def test_texture_list_entries_and_assimilation_textures_are_looked_up(game):
    sod = convert_version(ship(), "1.93")[0]
    sod.nodes[1].mesh.textures = [Texture(name="hulltex"), Texture(name="hull_bump", flags=0x200)]
    sod.nodes[3].mesh.assimilation_texture = "glow_B"
    [findings] = run_check({"ship.sod": sod}, game).values()
    assert codes(findings) == [("X701", "nodes[1].mesh.textures[1].name"), ("X701", "nodes[3].mesh.assimilation_texture")]


def test_a_texture_file_that_is_not_a_tga_is_reported_once_per_file(game, tmp_path):
    textures, _ = game
    (textures / "HULLTEX.TGA").write_bytes(tga_bytes()[:25])
    result = run_check({"a.sod": ship(), "b.sod": ship()}, game)
    for findings in result.values():
        [bad] = [f for f in findings if f.code == "X702"]
        assert bad.path == "nodes[1].mesh.texture" and "needs 30" in bad.message and "2 nodes" in bad.message


def test_the_first_texture_folder_that_has_a_name_wins(game, tmp_path):
    textures, sprites = game
    mod = tmp_path / "mod"
    mod.mkdir()
    (mod / "hulltex.tga").write_bytes(b"broken")
    both = load_resources([mod, textures], [sprites])
    assert both.textures is not None and both.textures.files["hulltex"] == mod / "hulltex.tga"
    [findings] = check({Path("s.sod"): file_facts(ship())}, both).values()
    assert codes(findings) == [("X702", "nodes[1].mesh.texture")]
    with pytest.raises(NotADirectoryError):
        load_resources([tmp_path / "nowhere"], None)


def test_sprites_are_cut_at_the_first_underscore_and_lower_cased(game):
    assert sprite_key("RedStrobe_01_b") == "redstrobe" and sprite_key("greenconst") == "greenconst"
    sod = ship()
    sod.nodes[6].name = "redstorbe_02"
    sod.nodes[8].emitter = "plasmamedd"
    [findings] = run_check({"ship.sod": sod}, game).values()
    assert codes(findings) == [("X711", "nodes[6].name"), ("X712", "nodes[8].emitter")]
    sprite, emitter = (f for f in findings if f.code.startswith("X"))
    assert "'redstorbe'" in sprite.message and sprite.severity == "warning"
    assert "'plasmamedd'" in emitter.message and emitter.severity == "error"


def test_names_are_not_checked_against_resources_not_given():
    facts = {Path("s.sod"): file_facts(ship(hull="gone"))}
    [findings] = check(facts, Resources()).values()
    assert codes(findings) == []


def test_lighting_materials_defined_differently_are_reported_to_every_checked_file(game):
    result = run_check({"a.sod": ship(), "b.sod": ship(diffuse=(1, 0, 0)), "c.sod": ship()}, game)
    for name in ("a.sod", "b.sod", "c.sod"):
        [conflict] = [f for f in result[Path(name)] if f.code == "X721"]
        assert conflict.path == "lighting_materials[0]" and "'hull'" in conflict.message
        assert "2 different values in 3 files" in conflict.message and "not known" in conflict.message
    [here] = [f for f in result[Path("b.sod")] if f.code == "X721"]
    assert "here diffuse (1, 0, 0); diffuse (0.8, 0.8, 0.8) in a.sod, c.sod" in here.message


def test_base_files_take_part_but_get_no_findings(game):
    result = run_check({"mod.sod": ship(diffuse=(1, 0, 0))}, game, base={"stock.sod": ship()})
    assert list(result) == [Path("mod.sod")]
    [conflict] = [f for f in result[Path("mod.sod")] if f.code == "X721"]
    assert "in stock.sod" in conflict.message
    assert codes(run_check({"mod.sod": ship()}, game, base={"stock.sod": ship()})[Path("mod.sod")]) == []


def test_the_extra_byte_and_a_second_definition_in_one_file_are_not_conflicts(game):
    one, other = convert_version(ship(), "1.93")[0], ship()
    one.lighting_materials[0].extra = 1
    other.lighting_materials.append(LightingMaterial(name="hull", diffuse=[0, 0, 1]))  # validate's L302
    result = run_check({"a.sod": one, "b.sod": other}, game)
    assert [f.code for f in result[Path("b.sod")] if f.code in ("X721", "L302")] == ["L302"]
    assert codes(result[Path("a.sod")]) == []


def test_duplicate_hardpoint_names_are_reported_at_each_repeat(game):
    sod = ship()
    sod.nodes[11].name = "HP01"
    sod.nodes.append(Node(name="hp01", parent="root"))
    [findings] = run_check({"ship.sod": sod}, game).values()
    assert codes(findings) == [("X731", "nodes[11].name"), ("X731", "nodes[12].name")]
    assert "3 nodes (10, 11, 12" in findings[-1].message


def test_sprite_table_problems_are_findings_of_the_table(tmp_path):
    (tmp_path / "a.spr").write_text("sprite_table\n@include gone.spr\n@bogus=1\n")
    found = table_findings(Resources(sprites=load_tables([tmp_path])))
    assert [(f.code, f.path) for f in found[tmp_path / "a.spr"]] == [("X741", "line 3"), ("X742", "line 2")]


def test_facts_survive_pickling():
    import pickle

    facts = file_facts(ship())
    assert isinstance(pickle.loads(pickle.dumps(facts)), FileFacts)


# --------------------------------------------------------------------------------------------
# the command


def write_mod(tmp_path: Path, sods: dict[str, Sod]) -> Path:
    mod = tmp_path / "mod"
    mod.mkdir(exist_ok=True)
    for name, sod in sods.items():
        sodschema.save(sod, mod / name)
    return mod


def test_the_command_prints_findings_and_exits_1_on_an_error(game, tmp_path, capsys):
    textures, sprites = game
    mod = write_mod(tmp_path, {"good.sod": ship(), "bad.sod": ship(hull="nothere")})
    args = [str(mod), "--textures", str(textures), "--sprites", str(sprites)]
    assert main(["check", *args]) == 1
    out, err = capsys.readouterr()
    assert f"{mod / 'bad.sod'}: error X701 nodes[1].mesh.texture: texture 'nothere'" in out
    assert "good.sod" not in out and "1 error" in err
    assert main(["check", str(mod / "good.sod"), "--textures", str(textures), "--sprites", str(sprites)]) == 0


def test_folder_lists_end_at_a_double_dash(game, tmp_path, capsys):
    textures, sprites = game
    mod = write_mod(tmp_path, {"bad.sod": ship(hull="nothere")})
    assert main(["check", "--textures", str(textures), "--sprites", str(sprites), "--", str(mod)]) == 1
    assert "X701" in capsys.readouterr().out


def test_json_has_validates_shape(game, tmp_path, capsys):
    textures, sprites = game
    mod = write_mod(tmp_path, {"bad.sod": ship(hull="nothere")})
    (sprites / "broken.spr").write_text("sprite_table\n@bogus=1\n")
    (mod / "junk.sod").write_bytes(b"not a SOD file")
    assert main(["check", str(mod), "--textures", str(textures), "--sprites", str(sprites), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    assert set(document) == {"files", "counts"} and document["counts"] == {"error": 1, "warning": 1, "info": 0}
    table, sod, junk = document["files"]
    assert set(junk) == {"file", "error"} and junk["file"] == str(mod / "junk.sod")
    assert table == {"file": str(sprites / "broken.spr"), "version": None, "findings": [
        {"severity": "warning", "code": "X741", "message": "unknown setting @bogus: @bogus=1", "path": "line 2"}]}
    assert sod["file"] == str(mod / "bad.sod") and sod["version"] == "1.8"
    assert [set(f) for f in sod["findings"]] == [{"severity", "code", "message", "path"}]


def test_strict_quiet_and_missing_options(game, tmp_path, capsys):
    textures, sprites = game
    sod = ship()
    sod.nodes[6].name = "nolight"
    sod.nodes[1].local_transform = np.array([[-1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]], "<f4")  # T402 info
    mod = write_mod(tmp_path, {"warn.sod": sod})
    args = ["check", str(mod), "--textures", str(textures), "--sprites", str(sprites)]
    assert main(args) == 0
    assert "warning X711" in (out := capsys.readouterr().out) and "info T402" in out
    assert main([*args, "--strict", "-q"]) == 1
    assert "info T402" not in capsys.readouterr().out
    assert main(["check", str(mod)]) == 0
    err = capsys.readouterr().err
    assert "no --textures: texture names not checked" in err and "no --sprites" in err
    assert main(["check", str(mod), "--textures", str(tmp_path / "nowhere")]) == 2
    assert main(["check", str(mod), "--sprites", str(tmp_path / "nowhere")]) == 2
    assert main(["check", str(mod), "--sprites", str(textures)]) == 2
    assert "--sprites " + str(textures) + ": no .spr files there" in capsys.readouterr().err
    assert main(["check", str(mod), "--textures", str(sprites)]) == 2


def test_unreadable_inputs_fail_and_unreadable_base_files_do_not(game, tmp_path, capsys):
    textures, sprites = game
    mod = write_mod(tmp_path, {"good.sod": ship()})
    base = tmp_path / "base"
    base.mkdir()
    (base / "junk.sod").write_bytes(b"Storm3D_SW" + b"\x00" * 3)
    sodschema.save(ship(diffuse=(0, 0, 1)), base / "stock.sod")
    sodschema.save(ship(), base / "good_copy.sod")
    args = ["check", str(mod), "--textures", str(textures), "--sprites", str(sprites), "--base", str(base)]
    assert main(args) == 0
    out, err = capsys.readouterr()
    assert "junk.sod" in err and not any(line.startswith(str(base)) for line in out.splitlines())
    assert f"{mod / 'good.sod'}: warning X721 lighting_materials[0]" in out and "in stock.sod" in out
    (mod / "junk.sod").write_bytes(b"not a SOD file")
    assert main(args) == 1
    assert "junk.sod" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# the stock data


def stock() -> Path:
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    for sub in ("armada1", "textures/armada1", "sprites/armada1"):
        if not (root / sub).is_dir():
            pytest.fail(f"{root / sub} is missing")
    return root


# Worked out by hand from the files, not from the tool: the texture names of the stock files
# that no file of textures/armada1 has in any case (ls | grep -i): the 8 names of the corpus
# README, and the 8 names of the 1.0 and 1.2 files (whose tables the README did not count);
# and the sprite node names (lower-cased, cut at the first "_") that no @sprite_node line of
# any stock table holds (grep -i -w over sprites/armada1 finds none of them anywhere). They
# cover the files of LISTED_VERSIONS, every version of the stock files; the independent
# look-ups below hold the check to the folder and the table text for any file it can read.
LISTED_VERSIONS = {"1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.93"}
STOCK_MISSING_TEXTURES = {
    "Borpod9.SOD": ["noIcon"],
    "Mbg01.SOD": ["Mbg01.1", "Mbg01.2", "Mbg01.3", "Mbg01.4", "Mbg01.5", "Mbg01.6"],
    "Mcomet.SOD": ["mcomet", "mdmooncor", "mdmoonglo"],
    "Mplanet.SOD": ["Mplanet"],
    "Mplasma.SOD": ["Mplasma"],
    "Mstars.SOD": ["Mstars"],
    "Wshldinv.SOD": ["Wshldinv2"],
    "Wtetrion.SOD": ["Wtetrion"],
    "Wviracod.SOD": ["Wviralcode"],
}
STOCK_MISSING_SPRITES = {
    "Fturret.sod": ["assimbigftur1", "assimbigftur2", "assimmediumftur1", "assimsmallftur1", "assimsmallftur2"],
    "Klipod5.SOD": ["kppoleron"],
    "Ksensor.SOD": ["assimbigfsup1", "assimbigftur1", "assimbigftur2", "assimsmallfre12", "assimsmallfsup1"],
    "Kturret.SOD": ["assimbigftur1", "assimbigftur2", "assimmediumftur1", "assimsmallftur1", "assimsmallftur2"],
    "Kturret2.SOD": ["assimbigftur1", "assimbigftur2", "assimmediumftur1", "assimsmallftur1", "assimsmallftur2"],
    "Mborgpl.SOD": ["borgpl"],
    "Mearthbg.SOD": ["erthglbg"],
    "Mearthmn.SOD": ["moonerth"],
    "Rsensor.SOD": ["assimbigftur1", "assimmediumftur1", "assimsmallfsup1", "assimsmallftur1", "assimsmallftur2"],
    "Rturret.SOD": ["assimbigftur1", "assimbigftur2", "assimmediumftur1", "assimsmallfsen2", "assimsmallftur1"],
    "Zneubase.SOD": ["assimbigfre21", "assimbigfre22", "assimmediumfmin1", "assimsmallfbas1", "assimsmallfre22"],
}


def stock_versions() -> dict[str, str]:
    """armada1 file name -> version, from the corpus manifest."""
    rows = [need(p.values[0]) for p in corpus_files(supported=None) if p.values[0] is not None]
    return {r.path.name: r.version for r in rows if r.name.startswith("armada1/")}


@pytest.fixture(scope="module")
def stock_check():
    root = stock()
    buffer, errors = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(errors):
        status = main(["check", str(root / "armada1"), "--textures", str(root / "textures" / "armada1"),
                       "--sprites", str(root / "sprites" / "armada1"), "--json", "-j", "2"])
    return status, json.loads(buffer.getvalue()), errors.getvalue()


def _by_code(document, code: str, *, versions: set[str] | None = None) -> dict[str, list[str]]:
    """File name -> the first quoted name of each finding of ``code`` (files of ``versions``)."""
    found: dict[str, list[str]] = {}
    for entry in document["files"]:
        if versions is not None and entry.get("version") not in versions:
            continue
        for f in entry.get("findings", []):
            if f["code"] == code:
                found.setdefault(Path(entry["file"]).name, []).append(f["message"].split("'")[1])
    return {name: sorted(values) for name, values in found.items()}


def test_stock_check_reports_exactly_the_textures_not_in_the_copy(stock_check):
    status, document, _ = stock_check
    root = stock()
    assert status == 1
    assert _by_code(document, "X701", versions=LISTED_VERSIONS) == STOCK_MISSING_TEXTURES
    assert sum(len(v) for v in STOCK_MISSING_TEXTURES.values()) == 16
    assert _by_code(document, "X702") == {}
    # any file: a name reported is truly absent from the folder, in any case
    files = {p.name.lower() for p in (root / "textures" / "armada1").iterdir()}
    for names in _by_code(document, "X701").values():
        assert not [n for n in names if f"{n.lower()}.tga" in files]


def _sprite_keys(document, *, versions: set[str] | None = None) -> dict[str, list[str]]:
    found = {}
    for name, nodes in _by_code(document, "X711", versions=versions).items():
        found[name] = sorted(sprite_key(node) for node in nodes)  # the first node named; all select one sprite
    return found


def test_stock_check_reports_exactly_the_sprites_no_stock_table_defines(stock_check):
    _, document, _ = stock_check
    root = stock()
    assert _sprite_keys(document, versions=LISTED_VERSIONS) == STOCK_MISSING_SPRITES
    assert len({s for v in STOCK_MISSING_SPRITES.values() for s in v}) == 18
    assert _by_code(document, "X712") == {} and _by_code(document, "X731") == {}
    # any file: a sprite reported is on no @sprite_node line of any table (a plain text search)
    text = "\n".join(p.read_text(encoding="latin-1").lower() for p in (root / "sprites" / "armada1").iterdir())
    defined = {line.split()[1] for line in text.splitlines() if line.strip().startswith("@sprite_node ")}
    for keys in _sprite_keys(document).values():
        assert not set(keys) & defined


def test_stock_check_reports_the_shared_lighting_materials_and_the_tables_typos(stock_check):
    _, document, _ = stock_check
    names = {name for values in _by_code(document, "X721").values() for name in values}
    # the same count made independently: names with more than one set of values among the
    # files the check read (each file's first definition)
    values: dict[str, set] = {}
    for entry in document["files"]:
        if entry.get("version") is None:
            continue
        sod = sodschema.load(entry["file"])
        seen = set()
        for m in sod.lighting_materials:
            if m.name not in seen:
                seen.add(m.name)
                key = (np.asarray([m.ambient, m.diffuse, m.specular], "<f4").tobytes(),
                       np.float32(m.specular_power).tobytes(), lighting_model(m, sod.version))
                values.setdefault(m.name, set()).add(key)
    assert names == {name for name, variants in values.items() if len(variants) > 1}
    if not (set(stock_versions().values()) - LISTED_VERSIONS) & set(SUPPORTED):
        # the 35 for stock Armada counted the files of 1.4 and later by their bytes;
        # compared by meaning (1.2 and 1.4 store the model one higher) Default, base_grey1 and
        # mat1 are one material each there (32), and the 1.2 files differ from others in mat1
        # and mat5 (worked out apart, over the manifest's files: 34)
        assert len(names) == 34
    assert {"team_Bglow", "base_borg", "mat1", "mat5"} <= names and not {"Default", "base_grey1"} & names
    tables = [e for e in document["files"] if "findings" in e and e["version"] is None]
    assert sorted((Path(e["file"]).name, f["code"], f["path"]) for e in tables for f in e["findings"]) == [
        ("asteroid.spr", "X741", "line 49"), ("damage.spr", "X741", "line 75"), ("lights.spr", "X741", "line 60")]


def test_stock_check_keeps_validates_findings_for_corpus_fgalaxy_and_fails_only_the_unreadable_versions(stock_check):
    _, document, errors = stock_check
    root = stock()
    versions = stock_versions()
    expected_failures = sorted(name for name, version in versions.items() if version not in SUPPORTED)
    failed = sorted(Path(line.split(": ")[1]).name for line in errors.splitlines() if "not supported" in line)
    assert failed == expected_failures
    in_place = sorted(Path(e["file"]).name for e in document["files"] if "error" in e)
    assert in_place == expected_failures
    checked = {Path(e["file"]).name: e for e in document["files"] if e.get("version") is not None}
    assert len(checked) == len(versions) - len(expected_failures)
    sample = checked["Fgalaxy.SOD"]
    own = [f for f in sample["findings"] if not f["code"].startswith("X")]
    assert own == [f.to_dict() for f in validate(sodschema.load(root / "armada1" / "Fgalaxy.SOD"))]


# --------------------------------------------------------------------------------------------
# faults planted in copies of a stock ship


def _node_index(sod: Sod, name: str) -> int:
    return next(i for i, n in enumerate(sod.nodes) if n.name == name)


def test_planted_faults_in_corpus_fgalaxy_are_found_with_the_right_code_and_path(tmp_path, capsys):
    root = stock()
    original = sodschema.load(root / "armada1" / "Fgalaxy.SOD")
    faulty = sodschema.load(root / "armada1" / "Fgalaxy.SOD")
    hull, lod = _node_index(faulty, "obj11"), _node_index(faulty, "fentd")
    faulty.nodes[hull].mesh.texture = faulty.nodes[lod].mesh.texture = "FEntDx"   # a renamed texture
    light = _node_index(faulty, "redstrobe_2")
    faulty.nodes[light].name = "redstorbe_2"                                       # a misspelt sprite
    engine = _node_index(faulty, "plasmamed_1")
    faulty.nodes[engine].emitter = "plasmamedium"                                  # no such emitter
    changed = sodschema.load(root / "armada1" / "Fgalaxy.SOD")
    warp = next(i for i, m in enumerate(changed.lighting_materials) if m.name == "warp_fed")
    changed.lighting_materials[warp].diffuse = np.array([1.0, 0.0, 0.5], "<f4")   # one material changed
    mod = write_mod(tmp_path, {"Fgalaxy.SOD": faulty, "Fgalaxy2.SOD": changed})
    shutil.copy(root / "armada1" / "Fgalaxy.SOD", mod / "Fgalaxy_stock.SOD")
    assert sodschema.load(mod / "Fgalaxy_stock.SOD") == original

    status = main(["check", str(mod), "--textures", str(root / "textures" / "armada1"),
                   "--sprites", str(root / "sprites" / "armada1"), "--json"])
    assert status == 1
    document = json.loads(capsys.readouterr().out)
    found = {Path(e["file"]).name: [(f["code"], f["path"]) for f in e["findings"] if f["code"].startswith("X")]
             for e in document["files"] if e.get("version") is not None}
    conflict = ("X721", f"lighting_materials[{warp}]")
    assert found == {
        "Fgalaxy.SOD": [("X701", f"nodes[{hull}].mesh.texture"), ("X711", f"nodes[{light}].name"),
                        ("X712", f"nodes[{engine}].emitter"), conflict],
        "Fgalaxy2.SOD": [conflict],
        "Fgalaxy_stock.SOD": [conflict],
    }
    messages = {f["code"]: f["message"] for e in document["files"] if Path(e["file"]).name == "Fgalaxy.SOD"
                for f in e["findings"]}
    assert "'FEntDx' (used by 2 nodes: 'obj11', 'fentd')" in messages["X701"]
    assert "'redstorbe'" in messages["X711"] and "'plasmamedium'" in messages["X712"]
    assert "diffuse (1, 0, 0.5) in Fgalaxy2.SOD" in messages["X721"]


def test_a_broken_copy_of_a_texture_of_corpus_fgalaxy_in_a_mod_folder_is_reported(tmp_path, capsys):
    root = stock()
    hull = _node_index(sodschema.load(root / "armada1" / "Fgalaxy.SOD"), "obj11")
    textures = tmp_path / "modtextures"
    textures.mkdir()
    whole = (root / "textures" / "armada1" / "Fentd.tga").read_bytes()
    (textures / "fentd.TGA").write_bytes(whole[:len(whole) // 2])
    status = main(["check", str(root / "armada1" / "Fgalaxy.SOD"), "--textures", str(textures),
                   "--textures", str(root / "textures" / "armada1"), "--json"])
    assert status == 1
    [entry] = json.loads(capsys.readouterr().out)["files"]
    [bad] = [f for f in entry["findings"] if f["code"] == "X702"]
    assert bad["path"] == f"nodes[{hull}].mesh.texture" and "fentd.TGA" in bad["message"] and "needs" in bad["message"]


def test_the_docs_example_is_what_the_command_prints(capsys):
    root = stock()
    text = (Path(__file__).resolve().parent.parent / "docs" / "check.md").read_text(encoding="utf-8")
    block = text.split("$ sod check examples/shuttle.sod", 1)[1].split("```", 1)[0]
    command, *printed = block.strip("\n").split("\n")
    printed = printed[:printed.index("$ echo $?")]
    shuttle = Path(__file__).resolve().parent.parent / "examples" / "shuttle.sod"
    status = main(["check", str(shuttle), "--textures", str(root / "textures" / "armada1"),
                   "--sprites", str(root / "sprites" / "armada1")])
    out, err = capsys.readouterr()
    actual = (out + err).replace(str(root), "../shared/corpus").replace(str(shuttle), "examples/shuttle.sod")
    assert actual.splitlines() == printed and status == 1
    assert command.strip() == "--textures ../shared/corpus/textures/armada1 --sprites ../shared/corpus/sprites/armada1"


def test_the_benchmark_runs_and_reports_the_target():
    """bench/check.py --quick as a smoke test: it runs and reports; no time is asserted."""
    import os
    import subprocess
    import sys

    stock()
    top = Path(__file__).resolve().parent.parent
    run = subprocess.run([sys.executable, str(top / "bench" / "check.py"), "--quick"], capture_output=True,
                         text=True, cwd=top, timeout=600, env=dict(os.environ))
    assert run.returncode == 0, run.stderr[-3000:]
    for line in ("sod check (all cores)", "sod validate -j 1", "check / validate", "files checked", "target:"):
        assert line in run.stdout
    checked = int(run.stdout.split("files checked", 1)[1].split()[0])
    assert checked == 207  # every corpus file: every version is read


# --------------------------------------------------------------------------------------------
# texture LOD chains


def test_lod_chains_half_the_size_each_no_gap_no_copy_without_its_base(tmp_path):
    from sodschema.game.modcheck import lod_findings

    textures = tmp_path / "textures"
    textures.mkdir()
    files = {"Hull.tga": (64, 32), "Hull.1": (32, 16), "HULL.2": (16, 8), "hull.3": (8, 8), "hull.4": (4, 4),
             "Glow.tga": (16, 16), "glow.2": (4, 4), "glow.3": (2, 2),           # no glow.1: a gap
             "Lost.1": (8, 8),                                                    # no Lost.tga
             "Tiny.tga": (1, 2), "tiny.1": (1, 1),                                # halves round down, at least 1
             "Tile.tga": (8, 8), "Tile.1.tga": (8, 8), "Tile.5": (1, 1)}          # a texture of its own; no level 5
    for name, (width, height) in files.items():
        (textures / name).write_bytes(tga_bytes(width, height))
    (textures / "Broken.tga").write_bytes(tga_bytes(4, 4))
    (textures / "Broken.1").write_bytes(tga_bytes(2, 2)[:20])
    found = lod_findings(load_resources([textures]))
    assert {path.name: [(f.code, f.severity) for f in fs] for path, fs in found.items()} == {
        "Broken.1": [("X706", "error")],
        "glow.2": [("X704", "warning")],
        "hull.3": [("X703", "warning")],   # hull.4 is half of hull.3 as it is: fine
        "Lost.1": [("X705", "warning")],
    }
    [size] = found[textures / "hull.3"]
    assert size.message == "hull.3 is 8x8; half of HULL.2 (16x8) is 8x4" and size.path == ""
    assert "no glow.1" in found[textures / "glow.2"][0].message
    assert "no Lost.tga" in found[textures / "Lost.1"][0].message


def test_lod_copies_in_a_mod_folder_are_compared_with_the_texture_the_game_takes(tmp_path, capsys):
    from sodschema.game.modcheck import lod_findings

    mod, game = tmp_path / "mod", tmp_path / "game"
    mod.mkdir()
    game.mkdir()
    (mod / "hulltex.tga").write_bytes(tga_bytes(64, 64))     # the mod's bigger texture ...
    (game / "Hulltex.tga").write_bytes(tga_bytes(32, 32))
    (game / "Hulltex.1").write_bytes(tga_bytes(16, 16))      # ... and the game's copy, half of the old one
    (game / "glowtex.tga").write_bytes(tga_bytes())
    found = lod_findings(load_resources([mod, game]))
    assert [(p.name, [f.code for f in fs]) for p, fs in found.items()] == [("Hulltex.1", ["X703"])]
    assert "half of hulltex.tga (64x64) is 32x32" in found[game / "Hulltex.1"][0].message
    sprites = tmp_path / "sprites"
    sprites.mkdir()
    (sprites / "lights.spr").write_text(TABLE)
    sod = write_mod(tmp_path, {"ship.sod": ship()})
    assert main(["check", str(sod), "--textures", str(mod), "--textures", str(game), "--sprites", str(sprites)]) == 0
    assert f"{game / 'Hulltex.1'}: warning X703 (file): Hulltex.1 is 16x16" in capsys.readouterr().out


def test_the_corpus_textures_hold_the_games_complete_lod_chains_and_its_tiles_are_none():
    """The stock folder holds the game's own distant copies: 243 files ``NAME.1`` to ``NAME.4``,
    every chain complete and halving, so they give no finding, and one stray ``Fpod.6`` (92
    bytes), outside the levels the game reads, which is not taken for a copy. The background
    tiles (``NAME.1.tga``) are textures, not copies."""
    from sodschema.game.modcheck import lod_findings

    root = stock()
    folder = root / "textures" / "armada1"
    resources = load_resources([folder])
    tiles = sorted(p.name for p in folder.iterdir() if p.name.count(".") > 1)
    assert len(tiles) == 48 and tiles[0] == "MbgBorg.1.tga"   # the background tiles, 6 of each of 8 backgrounds
    copies = sorted(p for p in folder.iterdir() if p.suffix[1:].isdigit())
    lods = resources.textures.lods
    assert len(copies) == 244 and sum(map(len, lods.values())) == 243
    assert set(copies) - {path for levels in lods.values() for path in levels.values()} == {folder / "Fpod.6"}
    for key, levels in lods.items():
        assert key in resources.textures.files                       # each chain has its texture
        assert sorted(levels) == list(range(1, max(levels) + 1))     # and no gap
    assert all(v == [] for v in lod_findings(resources).values())
    assert "mbgborg.1" in resources.textures.files and "mbgborg" not in lods


def test_of_two_copies_of_a_level_in_one_folder_the_one_beside_the_texture_taken_counts(tmp_path):
    from sodschema.game.modcheck import lod_findings

    textures = tmp_path / "Textures"
    for sub in ("Index8", "RGB"):
        (textures / sub).mkdir(parents=True)
    (textures / "RGB" / "Hull.tga").write_bytes(tga_bytes(8, 8))
    (textures / "RGB" / "Hull.1").write_bytes(tga_bytes(4, 4))
    (textures / "Index8" / "Hull.1").write_bytes(tga_bytes(2, 2))   # first in path order, not beside Hull.tga
    resources = load_resources([textures])
    assert resources.textures.lods == {"hull": {1: textures / "RGB" / "Hull.1"}}
    assert lod_findings(resources) == {}
