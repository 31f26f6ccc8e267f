"""Texture files found by name (:mod:`sodschema.game.texturefiles`): the true-colour copy of a name
over a palette copy, the first folder over the next, and what ``-v`` says of the choice in
``sod render``, ``sod convert --to`` and ``sod check``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import sodschema
from sodschema import LightingMaterial, LightingModel, Mesh, Node, NodeType, Sod, VertexLightingGroup
from sodschema.cli import main
from sodschema.game.texturefiles import TextureFolder, colour_kind

Image = pytest.importorskip("PIL.Image")

RED, BLUE = (255, 0, 0), (0, 0, 255)


def game_textures(root: Path, name: str = "Hull") -> Path:
    """A game's ``Textures`` folder as it ships: ``Index8/NAME.tga`` (an 8-bit palette copy, blue)
    beside ``RGB/NAME.tga`` (24-bit, red). ``Index8`` comes first in path order."""
    (root / "Index8").mkdir(parents=True)
    (root / "RGB").mkdir()
    Image.new("RGB", (4, 4), BLUE).convert("P").save(root / "Index8" / f"{name}.tga")
    Image.new("RGB", (4, 4), RED).save(root / "RGB" / f"{name.lower()}.tga")
    return root


def textured_triangle(texture: str = "hull") -> Sod:
    mesh = Mesh(texture=texture, vertices=[[-1, 1, 0], [1, 1, 0], [-1, -1, 0]], texcoords=[[0, 0], [1, 0], [0, 1]],
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="flat", faces=[[[0, 0], [1, 1], [2, 2]]])])
    return Sod(version="1.8", lighting_materials=[LightingMaterial(name="flat", lighting_model=LightingModel.CONSTANT)],
               nodes=[Node(name="root"), Node(node_type=NodeType.MESH, name="hull", parent="root", mesh=mesh)])


def test_the_headers_say_what_each_copy_holds(tmp_path):
    root = game_textures(tmp_path / "Textures")
    assert colour_kind(root / "RGB" / "hull.tga") == "24-bit true colour"
    assert colour_kind(root / "Index8" / "Hull.tga") == "8-bit colour-mapped"
    (tmp_path / "broken.tga").write_bytes(b"no")
    assert colour_kind(tmp_path / "broken.tga").startswith("not a TGA image: 2 bytes")


def test_the_true_colour_copy_wins_over_the_palette_copy_before_it(tmp_path):
    root = game_textures(tmp_path / "Textures")
    folder = TextureFolder(root)
    assert folder.find("HULL") == root / "RGB" / "hull.tga"
    assert folder.passed_over["hull"] == [root / "Index8" / "Hull.tga"]
    image = folder.image("hull")
    assert not isinstance(image, str) and image.getpixel((0, 0)) == RED
    said = folder.describe("hull")
    assert said == (f"texture 'hull': {root / 'RGB' / 'hull.tga'} (24-bit true colour; over "
                    f"{root / 'Index8' / 'Hull.tga'} (8-bit colour-mapped))")
    assert folder.used == {"HULL": root / "RGB" / "hull.tga", "hull": root / "RGB" / "hull.tga"}


def test_a_name_held_once_is_taken_whatever_it_holds_and_the_first_folder_wins(tmp_path):
    game = game_textures(tmp_path / "Textures")
    mod = tmp_path / "mod"
    mod.mkdir()
    Image.new("RGB", (4, 4), BLUE).convert("P").save(mod / "hull.tga")  # the mod's own copy, 8-bit
    Image.new("RGB", (4, 4), BLUE).convert("P").save(mod / "deck.tga")
    folder = TextureFolder([mod, game])
    assert folder.find("hull") == mod / "hull.tga" and folder.find("deck") == mod / "deck.tga"
    assert "hull" not in folder.passed_over and folder.describe("deck").endswith("(8-bit colour-mapped)")
    assert TextureFolder(game).given and not TextureFolder(None).given and not TextureFolder([]).given
    with pytest.raises(NotADirectoryError):
        TextureFolder([mod, tmp_path / "nowhere"])


def test_render_draws_the_true_colour_copy_and_verbose_says_which(tmp_path, capsys):
    root = game_textures(tmp_path / "Textures")
    path = tmp_path / "ship.sod"
    sodschema.save(textured_triangle(), path)
    out = tmp_path / "ship.png"
    assert main(["render", str(path), "--textures", str(root), "--view", "back", "--size", "100x100",
                 "--no-hardpoints", "-o", str(out), "-v"]) == 0
    said = capsys.readouterr().out
    assert f"texture 'hull': {root / 'RGB' / 'hull.tga'} (24-bit true colour; over" in said
    pixels = np.asarray(Image.open(out).convert("RGB"))
    drawn = pixels[(pixels != pixels[0, 0]).any(axis=2)]
    assert len(drawn) and (drawn[:, 0] > 200).mean() > 0.9 and (drawn[:, 2] < 50).mean() > 0.9  # red, not blue
    assert main(["render", str(path), "--textures", str(root), "-o", str(out), "--force"]) == 0
    assert "texture 'hull'" not in capsys.readouterr().out  # only with -v


def test_convert_writes_the_true_colour_copy_and_verbose_says_which(tmp_path, capsys):
    root = game_textures(tmp_path / "Textures")
    path = tmp_path / "ship.sod"
    sodschema.save(textured_triangle(), path)
    out = tmp_path / "out"
    assert main(["convert", str(path), "--to", "gltf", "--textures", str(root), "-o", str(out) + "/", "-v"]) == 0
    assert f"  texture 'hull': {root / 'RGB' / 'hull.tga'} (24-bit true colour" in capsys.readouterr().out
    with Image.open(out / "hull.png") as png:
        assert png.convert("RGB").getpixel((0, 0)) == RED


def test_check_verbose_says_which_file_each_texture_is(tmp_path, capsys):
    root = game_textures(tmp_path / "Textures")
    path = tmp_path / "ship.sod"
    sodschema.save(textured_triangle("Hull"), path)
    assert main(["check", "--textures", str(root), str(path), "-v", "--json"]) == 0
    captured = capsys.readouterr()
    assert f"sod check: texture 'Hull': {root / 'RGB' / 'hull.tga'} (24-bit true colour" in captured.err
    assert json.loads(captured.out)["files"][0]["findings"] == []  # stdout stays one JSON document
    assert main(["check", "--textures", str(root), str(path)]) == 0
    assert "texture 'Hull'" not in capsys.readouterr().err
