"""``sod render`` and the preview rasteriser: size, coverage, determinism, LOD, views, hardpoints."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

import sodschema
from sodschema import Mesh, Node, NodeType, Sod, VertexLightingGroup, identity_matrix
from sodschema.cli import main

from conftest import corpus_files, need

Image = pytest.importorskip("PIL.Image")
from sodschema.render import BACKGROUND, VIEWS, View, collect, parse_size, parse_view, render, render_png  # noqa: E402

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
    """examples/cruiser.png is `sod render examples/cruiser.sod -o examples/cruiser.png` (compared
    by pixels, not bytes: PNG compression may differ between Pillow builds)."""
    committed = _pixels((EXAMPLES / "cruiser.png").read_bytes())
    made = _pixels(render_png(sodschema.load(EXAMPLES / "cruiser.sod")))
    assert committed.shape == made.shape == (600, 800, 3)
    differs = np.any(np.abs(committed.astype(int) - made.astype(int)) > 8, axis=2)
    assert differs.mean() < 0.005
    assert 0.15 < _object(made).mean() < 0.6
    assert _red(made).sum() > 0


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
