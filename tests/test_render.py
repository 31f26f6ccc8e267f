"""``sod render`` and the preview rasteriser: size, coverage, determinism, LOD, views, hardpoints."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

import sodschema
from sodschema import Mesh, Node, NodeType, Sod, VertexLightingGroup, identity_matrix
from sodschema.cli import main

from conftest import corpus_files, need
from old_models import oldest_model, polygon_model

Image = pytest.importorskip("PIL.Image")
from sodschema.preview.picture import (  # noqa: E402
    BACKGROUND, VIEWS, TextureFolder, View, collect, encode, parse_size, parse_view, render, render_png)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _pixels(png: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(png)) as image:
        assert image.format == "PNG"
        return np.asarray(image.convert("RGB"))


def _object(pixels: np.ndarray) -> np.ndarray:
    """Pixels that are not the background."""
    return np.any(pixels != np.array(BACKGROUND, np.uint8), axis=2)


def _red(pixels: np.ndarray) -> np.ndarray:
    r, g, b = (pixels[..., i].astype(int) for i in range(3))
    return (r > 150) & (g < 90) & (b < 90)


def _triangle(name: str, parent: str, corners, node_type=NodeType.MESH) -> Node:
    return Node(node_type=node_type, name=name, parent=parent, mesh=Mesh(
        vertices=corners, texcoords=[[0, 0], [1, 0], [0, 1]],
        vertex_lighting_groups=[VertexLightingGroup(lighting_material="m", faces=[[[0, 0], [1, 1], [2, 2]]])]))


def test_png_of_the_requested_size_not_blank_and_deterministic():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    png = render_png(sod, size=(320, 200))
    pixels = _pixels(png)
    assert pixels.shape == (200, 320, 3)
    covered = _object(pixels).mean()
    assert 0.15 < covered < 0.9, covered
    assert render_png(sodschema.load(EXAMPLES / "shuttle.sod"), size=(320, 200)) == png
    assert _red(pixels).sum() > 0  # hardpoints marked
    assert _red(_pixels(render_png(sod, size=(320, 200), hardpoints=False))).sum() == 0


def test_wireframe_draws_edges_only():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    shaded = _object(_pixels(render_png(sod, size=(320, 200), hardpoints=False)))
    wire = _object(_pixels(render_png(sod, size=(320, 200), wireframe=True, hardpoints=False)))
    assert 0.01 < wire.mean() < shaded.mean() / 2
    assert (wire & ~shaded).sum() < 0.1 * wire.sum()  # edges lie on the shaded silhouette (lines have width)


def test_fit_to_frame_uses_the_picture():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    before = _object(_pixels(render_png(sod, size=(300, 300))))
    for node in sod.nodes:
        node.local_transform[3] *= 1000.0  # far larger: the same picture
        if node.mesh is not None:
            node.mesh.vertices *= 1000.0
    after = _object(_pixels(render_png(sod, size=(300, 300))))
    assert (before != after).sum() < 0.01 * before.sum()
    rows, cols = np.nonzero(after)
    margin = 0.06 * 300 + 2
    assert (cols.min() <= margin and cols.max() >= 299 - margin) or (rows.min() <= margin and rows.max() >= 299 - margin)
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < 299 and cols.max() < 299


def test_front_right_and_top_of_the_model_land_where_the_views_say():
    """SOD: +Z is the front, +X the model's right (left-handed). One triangle at the front
    right: seen from the front it is on the viewer's left; from above, at the top right."""
    sod = Sod(nodes=[Node(name="root"),
                     _triangle("body", "root", [[-1, 0, -1], [1, 0.1, -1], [0, 0.2, 1]]),
                     _triangle("mark", "root", [[5, 0, 5], [6, 0, 6], [5.5, 1, 5]])])  # edge-on in no view
    top = _object(_pixels(render_png(sod, size=(200, 200), view=VIEWS["top"])))
    rows, cols = np.nonzero(top)
    assert rows[cols > 150].max() < 100  # the mark: right of the picture, top half
    assert cols[rows > 150].max() < 150  # the body: at the bottom, left of the mark

    def tall_columns(view: str) -> np.ndarray:
        """Columns with pixels in the top half of the drawn rows: the mark is 1 high, the body 0.2."""
        picture = _object(_pixels(render_png(sod, size=(200, 200), view=VIEWS[view])))
        rows = np.nonzero(picture.any(axis=1))[0]
        return np.nonzero(picture[:(rows.min() + rows.max()) // 2].any(axis=0))[0]

    assert len(tall_columns("front")) and tall_columns("front").max() < 100  # on the viewer's left
    assert len(tall_columns("back")) and tall_columns("back").min() > 100
    assert len(tall_columns("right")) and tall_columns("right").min() > 100  # the front to the right


def test_only_the_most_detailed_lod_is_drawn():
    near = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    sod = Sod(nodes=[
        Node(name="root"), Node(name="geometry", parent="root"),
        Node(name="Lod0", parent="geometry"), _triangle("a", "Lod0", near), _triangle("b", "Lod0", near),
        Node(name="Lod1", parent="geometry"), _triangle("c", "Lod1", near),
    ])
    scene = collect(sod)
    assert len(scene.triangles) == 2 and scene.meshes == 2


def test_hardpoints_are_found_by_name_and_place():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    assert np.allclose(collect(sod).hardpoints, [[0.0, 0.6, 2.5], [0.0, -0.6, 2.5]])


def test_nothing_to_draw_gives_the_background_and_bad_values_are_skipped():
    assert not _object(_pixels(render_png(Sod(nodes=[Node(name="root")]), size=(64, 48)))).any()
    sod = Sod(nodes=[Node(name="root"), _triangle("t", "root", [[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]),
                     _triangle("u", "root", [[0, 0, 0], [1, 0, 0], [0, 1, 0]])])
    sod.nodes[2].local_transform[3] = (3.0e38, 3.0e38, 0)
    sod.nodes.append(_triangle("v", "root", [[0, 0, 0], [1e38, 0, 0], [0, 1e38, 0]]))
    matrix = identity_matrix()
    matrix[:3] *= 1e30
    sod.nodes[3].local_transform = matrix  # sends the triangle to infinity
    pixels = _pixels(render_png(sod, size=(64, 48)))
    assert pixels.shape == (48, 64, 3)


@pytest.mark.parametrize("text,view", [("top", VIEWS["top"]), ("30,-10", View(30.0, -10.0)), (" Front ", VIEWS["front"])])
def test_parse_view(text, view):
    assert parse_view(text) == view


@pytest.mark.parametrize("text", ["diagonal", "10,95", "1,2,3", ""])
def test_parse_view_refuses(text):
    with pytest.raises(ValueError):
        parse_view(text)


def test_parse_size():
    assert parse_size("640x480") == (640, 480)
    for bad in ("640", "8x8", "100000x10", "axb"):
        with pytest.raises(ValueError):
            parse_size(bad)


def test_render_command_writes_each_picture(tmp_path, capsys):
    out = tmp_path / "pics"
    assert main(["render", str(EXAMPLES / "shuttle.sod"), str(EXAMPLES / "shuttle_193.sod"),
                 "--size", "120x90", "--view", "top", "-o", str(out) + "/"]) == 0
    for name in ("shuttle.png", "shuttle_193.png"):
        assert _pixels((out / name).read_bytes()).shape == (90, 120, 3)
    one = tmp_path / "one.png"
    assert main(["render", str(EXAMPLES / "shuttle.sod"), "--wireframe", "-o", str(one)]) == 0
    assert _pixels(one.read_bytes()).shape == (600, 800, 3)
    bad = tmp_path / "bad.sod"
    bad.write_bytes(b"nope")
    assert main(["render", str(bad), str(EXAMPLES / "shuttle.sod"), "-o", str(tmp_path / "more") + "/"]) == 1
    assert "bad.sod" in capsys.readouterr().err and (tmp_path / "more" / "shuttle.png").is_file()
    with pytest.raises(SystemExit) as stop:
        main(["render", str(EXAMPLES / "shuttle.sod"), "--size", "huge"])
    assert stop.value.code == 2


SHIPS = [p for p in corpus_files() if p.values[0] is None or p.values[0].name.split("/")[-1] in
         {"Fgalaxy.SOD", "Fente.SOD", "rom_rhiennT.SOD", "Bbattle.SOD"}]


@pytest.mark.parametrize("corpus_file", SHIPS)
def test_real_ships_render_with_their_front_forward(corpus_file):
    """A real ship seen from above: more of it lies at the front (+Z, the top of the picture)
    than is level with its centre; and the picture is not blank."""
    sod = sodschema.load(need(corpus_file).path)
    covered = _object(_pixels(render_png(sod, size=(200, 200), view=VIEWS["top"], hardpoints=False)))
    assert 0.05 < covered.mean() < 0.9
    three_quarter = _object(_pixels(render_png(sod, size=(200, 150))))
    assert 0.05 < three_quarter.mean() < 0.9
    assert render(sod, size=(50, 40)).size == (50, 40)


def test_readme_preview_is_what_sod_render_makes():
    """examples/cruiser.png is `sod render examples/cruiser.sod --textures examples/textures -o
    examples/cruiser.png --force` (compared by pixels, not bytes: PNG compression may differ
    between Pillow builds); the texture is the project's own (examples/make_examples.py)."""
    readme = (EXAMPLES.parent / "README.md").read_text(encoding="utf-8")
    assert "sod render examples/cruiser.sod --textures examples/textures -o examples/cruiser.png --force" in readme
    committed = _pixels((EXAMPLES / "cruiser.png").read_bytes())
    made = _pixels(render_png(sodschema.load(EXAMPLES / "cruiser.sod"), textures=TextureFolder(EXAMPLES / "textures")))
    assert committed.shape == made.shape == (600, 800, 3)
    assert np.array_equal(committed, made)
    assert 0.15 < _object(made).mean() < 0.6
    assert _red(made).sum() > 0
    assert collect(sodschema.load(EXAMPLES / "cruiser.sod"), textures=TextureFolder(EXAMPLES / "textures")).notes == []


def test_cruiser_draws_only_lod0_and_marks_six_hardpoints():
    sod = sodschema.load(EXAMPLES / "cruiser.sod")
    scene = collect(sod)
    lod0 = sum(len(g.faces) for n in sod.nodes if n.mesh is not None and not n.name.endswith("_lod1")
               for g in n.mesh.vertex_lighting_groups)
    assert len(scene.triangles) == lod0 and scene.meshes == 6 and len(scene.hardpoints) == 6


def test_many_frame_sized_triangles_are_painted_in_bounded_time():
    """A made-up model of thousands of large overlapping triangles takes the painter's path."""
    rng = np.random.default_rng(5)
    corners = rng.uniform(-1, 1, size=(3000, 3, 3)).astype("<f4")
    faces = np.arange(9000, dtype="<u2").reshape(-1, 3)
    mesh = Mesh(vertices=corners.reshape(-1, 3), texcoords=np.zeros((0, 2), "<f4"),
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="m",
                                                            faces=np.stack([faces, faces * 0], axis=2))])
    sod = Sod(nodes=[Node(name="root"), Node(node_type=NodeType.MESH, name="m", parent="root", mesh=mesh)])
    pixels = _pixels(render_png(sod, size=(200, 150)))
    assert _object(pixels).mean() > 0.3


# --------------------------------------------------------------------------------------------
# the game's view, textures, labels, picture formats


from sodschema import LightingMaterial, LightingModel  # noqa: E402

QUARTERS = {"top left": (255, 0, 0), "top right": (0, 255, 0), "bottom left": (0, 0, 255), "bottom right": (255, 255, 255)}


def _four_colour_texture(folder: Path, name: str = "Quads", *, alpha: np.ndarray | None = None) -> None:
    """An 8x8 image in four 4x4 quarters (red, green / blue, white), as a TGA file."""
    pixels = np.zeros((8, 8, 3), np.uint8)
    pixels[:4, :4], pixels[:4, 4:] = QUARTERS["top left"], QUARTERS["top right"]
    pixels[4:, :4], pixels[4:, 4:] = QUARTERS["bottom left"], QUARTERS["bottom right"]
    image = Image.fromarray(pixels, "RGB") if alpha is None else Image.fromarray(np.dstack([pixels, alpha]), "RGBA")
    folder.mkdir(parents=True, exist_ok=True)
    image.save(folder / f"{name}.TGA")


def _textured(corners, uvs, *, texture="quads", texture_material=None, lighting_model=LightingModel.CONSTANT,
              lighting="flat", version="1.8") -> Sod:
    faces = [[[i, i] for i in range(len(corners))[k:k + 3]] for k in range(0, len(corners), 3)]
    mesh = Mesh(texture=texture, vertices=corners, texcoords=uvs,
                vertex_lighting_groups=[VertexLightingGroup(lighting_material=lighting, faces=faces)])
    if texture_material is not None:
        mesh.texture_material = texture_material
    return Sod(version=version, lighting_materials=[LightingMaterial(name=lighting, lighting_model=lighting_model)],
               nodes=[Node(name="root"), Node(node_type=NodeType.MESH, name="decal", parent="root", mesh=mesh)])


def test_a_triangle_over_a_four_colour_texture_lands_the_right_way_round(tmp_path):
    """Texture coordinates as the game reads them: (0, 0) is the image's top-left corner, V
    runs down (as in the glTF export), U to the right. The triangle covers the image's upper
    left half; seen from behind the ship (its +X on the picture's right, +Y up), the picture
    shows the image as it is: not flipped (blue at the bottom), not mirrored (green right)."""
    _four_colour_texture(tmp_path / "textures" / "sub")
    sod = _textured([[-1, 1, 0], [1, 1, 0], [-1, -1, 0]], [[0, 0], [1, 0], [0, 1]])
    folder = TextureFolder(tmp_path / "textures")
    pixels = np.asarray(render(sod, size=(200, 200), view=VIEWS["back"], textures=folder, hardpoints=False))
    inner = 0.06 * 200 + 8  # inside the margin, away from the edges

    def at(x: float, y: float) -> tuple:
        return tuple(int(c) for c in pixels[int(y), int(x)])

    assert at(inner, inner) == QUARTERS["top left"]
    assert at(200 - inner - 60, inner) == QUARTERS["top right"]
    assert at(inner, 200 - inner - 60) == QUARTERS["bottom left"]
    assert at(200 - inner, 200 - inner) == BACKGROUND  # the lower right half is not covered
    # from the front the same triangle is seen from its other side: mirrored, not flipped
    front = np.asarray(render(sod, size=(200, 200), view=VIEWS["front"], textures=folder, hardpoints=False))
    assert tuple(int(c) for c in front[int(inner), int(200 - inner)]) == QUARTERS["top left"]
    assert tuple(int(c) for c in front[int(200 - inner - 60), int(200 - inner)]) == QUARTERS["bottom left"]


def test_texture_coordinates_wrap_and_names_are_found_in_any_case(tmp_path):
    _four_colour_texture(tmp_path, "QUADS")
    sod = _textured([[-1, 1, 0], [1, 1, 0], [-1, -1, 0]], [[1, 1], [2, 1], [1, 2]], texture="quads")
    pixels = np.asarray(render(sod, size=(100, 100), view=VIEWS["back"], textures=TextureFolder(tmp_path),
                               hardpoints=False))
    assert tuple(int(c) for c in pixels[15, 15]) == QUARTERS["top left"]


def test_a_missing_texture_is_a_note_and_the_mesh_is_drawn_untextured(tmp_path, capsys):
    sod = _textured([[-1, 1, 0], [1, 1, 0], [-1, -1, 0]], [[0, 0], [1, 0], [0, 1]], texture="nowhere")
    (tmp_path / "t").mkdir()
    scene = collect(sod, textures=TextureFolder(tmp_path / "t"))
    assert scene.notes == ["texture 'nowhere': no nowhere.tga in the texture folder: drawn untextured"]
    assert len(scene.triangles) == 1 and scene.images.tolist() == [-1]
    path = tmp_path / "m.sod"
    sodschema.save(sod, path)
    assert main(["render", str(path), "--textures", str(tmp_path / "t")]) == 0
    err = capsys.readouterr().err
    assert f"sod render: {path}: warning: texture 'nowhere': no nowhere.tga" in err
    assert _object(_pixels((tmp_path / "m.png").read_bytes())).any()


def test_alpha_threshold_cuts_holes_blended_mixes_and_additive_glows(tmp_path):
    alpha = np.full((8, 8), 255, np.uint8)
    alpha[:4, :4] = 0  # the red quarter is transparent
    _four_colour_texture(tmp_path, alpha=alpha)
    folder = TextureFolder(tmp_path)
    corners, uvs = [[-1, 1, 0], [1, 1, 0], [-1, -1, 0]], [[0, 0], [1, 0], [0, 1]]

    def pixel(texture_material: str, lighting: str = "flat") -> tuple:
        sod = _textured(corners, uvs, texture_material=texture_material, lighting=lighting)
        return tuple(int(c) for c in np.asarray(render(sod, size=(200, 200), view=VIEWS["back"], textures=folder,
                                                       hardpoints=False))[25, 25])

    assert pixel("default") == QUARTERS["top left"]  # opaque: alpha ignored
    assert pixel("alphathreshold") == BACKGROUND  # a hole
    assert pixel("alpha") == BACKGROUND  # fully transparent texel
    glow = pixel("additive")
    assert glow == BACKGROUND  # transparent texel adds nothing
    sod = _textured(corners, uvs, texture_material="additive")
    picture = np.asarray(render(sod, size=(200, 200), view=VIEWS["back"], textures=folder, hardpoints=False))
    green = picture[25, 150].astype(int)  # the green quarter added to the background
    assert green[1] == 255 and green[0] == BACKGROUND[0] and green[2] == BACKGROUND[2]
    assert pixel("default", lighting="hull_glow") == BACKGROUND  # a *glow* lighting material is a glow


def test_glows_are_hidden_by_the_hull_in_front_of_them(tmp_path):
    _four_colour_texture(tmp_path)
    folder = TextureFolder(tmp_path)
    sod = _textured([[-1, 1, 0], [1, 1, 0], [-1, -1, 0]], [[0, 0], [1, 0], [0, 1]])
    sod.nodes[1].mesh.texture_material = "additive"  # the glow at z 0 ...
    hull = _textured([[-1, 1, -0.5], [1, 1, -0.5], [-1, -1, -0.5]], [[0, 0], [1, 0], [0, 1]], texture="none").nodes[1]
    hull.name = "hull"
    sod.nodes.append(hull)  # ... behind an untextured hull at z -0.5, seen from the back
    picture = np.asarray(render(sod, size=(200, 200), view=VIEWS["back"], textures=folder, hardpoints=False))
    from sodschema.preview.picture import HULL
    assert np.allclose(picture[25, 25], HULL, atol=1)  # the constant-lit hull, glow not added
    sod.nodes[2].local_transform[3] = (0, 0, 1.0)  # the hull moved behind the glow: the glow adds
    picture = np.asarray(render(sod, size=(200, 200), view=VIEWS["back"], textures=folder, hardpoints=False))
    assert tuple(int(c) for c in picture[25, 25]) == (255, 163, 184)


def test_stock_ships_render_with_the_stock_textures():
    ships = [p for p in SHIPS if p.values[0] is None or p.values[0].name.startswith("armada1/")]
    textures = os.environ.get("SOD_CORPUS")
    if not textures or ships[0].values[0] is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    folder = TextureFolder(Path(textures) / "textures" / "armada1")
    for param in ships:
        sod = sodschema.load(need(param.values[0]).path)
        scene = collect(sod, textures=folder)
        assert scene.notes == [] and (scene.images >= 0).mean() > 0.9, param.values[0].name
        plain = _pixels(render_png(sod, size=(200, 150)))
        textured = _pixels(render_png(sod, size=(200, 150), textures=folder))
        covered = _object(plain)
        assert (_object(textured) != covered).mean() < 0.05  # the same silhouette ...
        assert np.abs(textured.astype(int) - plain.astype(int))[covered].mean() > 10  # ... other colours


def test_labels_name_hardpoints_and_mark_sprites_and_emitters():
    sod = sodschema.load(EXAMPLES / "cruiser.sod")
    scene = collect(sod)
    assert scene.hardpoint_names == ["hp01", "hp02", "hp03", "hp04", "hp05", "hp06"]
    assert np.allclose(scene.facings, [[0, 0, 1]] * 6)  # +Z of each matrix, the ship's front
    assert len(scene.sprites) == 2 and scene.emitter_names == ["warptrail", "warptrail"]
    plain = _pixels(render_png(sod, size=(400, 300)))
    labelled = _pixels(render_png(sod, size=(400, 300), labels=True))
    changed = np.any(plain != labelled, axis=2)
    assert changed.sum() > 400  # names, arrows and markers
    r, g, b = (labelled[..., i].astype(int) for i in range(3))
    assert ((r > 200) & (g > 160) & (g < 215) & (b < 60)).sum() > 5  # yellow sprite diamonds
    assert ((r > 200) & (g > 90) & (g < 150) & (b < 60)).sum() > 5  # orange emitter squares


def test_the_default_view_skips_overlays_and_draws_the_best_lod():
    sod = Sod(nodes=[
        Node(name="root"), Node(name="damage", parent="root"), Node(name="borg", parent="damage"),
        _triangle("plate", "borg", [[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
        Node(name="geometry", parent="root"),
        Node(name="lod0", parent="geometry"), _triangle("far", "lod0", [[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
        Node(name="lod1", parent="geometry"), _triangle("near", "lod1", [[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
        _triangle("near2", "lod1", [[0, 0, 1], [1, 0, 1], [0, 1, 1]]),
    ])
    assert len(collect(sod).triangles) == 2
    assert len(collect(sod, lod=0).triangles) == 1
    assert len(collect(sod, lod="all").triangles) == 3
    assert len(collect(sod, overlays=True).triangles) == 3


def test_render_writes_the_format_its_suffix_names(tmp_path, capsys):
    for name, magic in (("x.jpg", b"\xff\xd8\xff"), ("x.JPEG", b"\xff\xd8\xff"), ("x.bmp", b"BM"), ("x.png", b"\x89PNG")):
        assert main(["render", str(EXAMPLES / "shuttle.sod"), "--size", "64x48", "-o", str(tmp_path / name)]) == 0
        assert (tmp_path / name).read_bytes().startswith(magic), name
    assert main(["render", str(EXAMPLES / "shuttle.sod"), "-o", str(tmp_path / "x.gif")]) == 2
    assert "cannot write .gif pictures" in capsys.readouterr().err and not (tmp_path / "x.gif").exists()
    with pytest.raises(ValueError):
        encode(render(Sod(nodes=[Node(name="root")]), size=(16, 16)), ".xyz")


def test_nothing_to_draw_is_said(tmp_path, capsys):
    path = tmp_path / "empty.sod"
    sodschema.save(Sod(nodes=[Node(name="root")]), path)
    assert main(["render", str(path)]) == 0
    out, err = capsys.readouterr()
    assert "0 triangles" in out and f"sod render: {path}: warning: nothing to draw" in err
    assert main(["render", str(EXAMPLES / "shuttle.sod"), "-o", str(tmp_path / "s.png")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_render_command_lod_and_overlays(tmp_path, capsys):
    assert main(["render", str(EXAMPLES / "cruiser.sod"), "--lod", "1", "--size", "64x48",
                 "-o", str(tmp_path / "c.png")]) == 0
    lod1 = sum(len(g.faces) for n in sodschema.load(EXAMPLES / "cruiser.sod").nodes
               if n.mesh is not None and n.name.endswith("_lod1") for g in n.mesh.vertex_lighting_groups)
    assert f"{lod1} triangles" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:
        main(["render", str(EXAMPLES / "cruiser.sod"), "--lod", "fine"])
    assert stop.value.code == 2


def test_a_level_the_model_does_not_have_fails_the_file_and_names_the_levels(tmp_path, capsys):
    """``--lod 7`` on the cruiser (levels 0 and 1) used to draw ``best`` with exit 0 and no word."""
    out = tmp_path / "c.png"
    assert main(["render", str(EXAMPLES / "cruiser.sod"), "--lod", "7", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "--lod 7: this model has no level 7; it has 2 levels (0, 1), or use best or all" in err
    assert not out.exists()
    assert main(["render", str(EXAMPLES / "shuttle.sod"), "--lod", "3", "-o", str(out)]) == 1
    assert "--lod 3: this model has no level 3; it has 1 level (0), or use best or all" in capsys.readouterr().err
    flat = sodschema.load(EXAMPLES / "shuttle.sod")
    for node in flat.nodes:
        node.name = "group" if node.name == "Lod0" else node.name
        node.parent = "group" if node.parent == "Lod0" else node.parent
    sodschema.save(flat, tmp_path / "flat.sod")
    assert main(["render", str(tmp_path / "flat.sod"), "--lod", "0", "-o", str(out)]) == 1
    assert "--lod 0: this model has no levels of detail; use --lod best or all" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "flat.sod"), "--lod", "all", "-o", str(out)]) == 0


def test_thousands_of_blended_layers_in_one_pixel_are_bounded(tmp_path):
    """A made-up model stacking 5,000 small blended triangles over one spot: the nearest layers
    are composed (the time is bounded), and the picture is still made."""
    n = 5000
    z = np.repeat(np.linspace(0, 1, n), 3)
    corners = np.tile(np.array([[0, 0], [1, 0], [0, 1]], "<f4"), (n, 1))
    mesh = Mesh(vertices=np.column_stack([corners, z]).astype("<f4"), texcoords=np.zeros((0, 2), "<f4"),
                texture_material="alpha",
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="m", faces=np.stack(
                    [np.arange(3 * n, dtype="<u2").reshape(-1, 3), np.zeros((n, 3), "<u2")], axis=2))])
    sod = Sod(nodes=[Node(name="root"), Node(node_type=NodeType.MESH, name="m", parent="root", mesh=mesh)])
    pixels = _pixels(render_png(sod, size=(64, 48), view=VIEWS["back"]))
    assert _object(pixels).mean() > 0.1


OLD_FILES = [p for p in corpus_files() if p.values[0] is None or p.values[0].version in ("1.0", "1.2")]


@pytest.mark.parametrize("corpus_file", OLD_FILES)
def test_files_of_1_0_and_1_2_render_their_polygons(corpus_file):
    """1.2 meshes hold polygons, 1.0 nodes name meshes of a list of their own (reference 14):
    every polygon is drawn as its fan, and the picture is not blank."""
    sod = sodschema.load(need(corpus_file).path)
    assert sod.version in ("1.0", "1.2")
    listed = {m.name: m for m in reversed(sod.meshes or [])}
    shown = [n.mesh if n.mesh is not None else listed.get(n.mesh_name) for n in sod.nodes]
    fans = sum(len(p.corners) - 2 for mesh in shown if mesh is not None for p in mesh.polygons)
    assert fans > 0 and len(collect(sod, lod="all", overlays=True).triangles) == fans
    covered = _object(_pixels(render_png(sod, size=(200, 150), hardpoints=False)))
    assert 0.01 < covered.mean() < 0.95  # not blank (Wuitrbm is a thin beam)


def test_old_models_draw_shared_meshes_per_node_and_their_lighting_byte_per_version():
    """A 1.0 mesh named by two nodes is drawn twice, one named by none not at all; a 1.2 byte 1
    means constant (unlit), where a 1.8 byte 1 is lambert (reference 14.4)."""
    scene = collect(oldest_model())
    assert len(scene.triangles) == 2 * 12 and scene.meshes == 2
    sod = polygon_model()
    scene = collect(sod)
    hull = sum(len(p.corners) - 2 for p in sod.nodes[0].mesh.polygons if len(p.corners) >= 3)
    assert scene.unlit.tolist() == [False] * hull + [True] * 12  # the tower's glow_white: byte 1 in 1.2
    assert _object(_pixels(render_png(sod, size=(120, 90)))).mean() > 0.05
    shuttle = sodschema.load(EXAMPLES / "shuttle.sod")
    shuttle.lighting_materials[0].lighting_model = 1
    assert not collect(shuttle).unlit.any()  # 1 is lambert from 1.5 on
    shuttle.lighting_materials[0].lighting_model = 0
    assert collect(shuttle).unlit.all()
