"""The architecture, read off the folders: each folder of ``sodschema/`` is one layer, a module
imports only its own folder and the layers below, no two modules import each other round in a
circle, no module reaches for another module's private name, nothing below the command line
prints, and field descriptions carry no version words of their own."""

from __future__ import annotations

import ast
import re
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
PACKAGE = TOP / "sodschema"

LAYERS: list[set[str]] = [
    {"base"},                      # knows nothing of the format: errors, atomic outputs, words
    {"format"},                    # the format: versions, building blocks, records, the schema, the walker
    {"codec"},                     # parse, build, sizeof, load, save (and the generated fast path)
    {"derived"},                   # derived from the schema by walking it: JSON, strategies, docs, hex view
    {"semantics"},                 # what a model means: scene, validation, version conversion
    {"game"},                      # the game's other files and the mod check
    {"gltf", "preview"},           # glTF both ways; the preview picture
    {"ready"},                     # a detailed model made game-ready: levels, textures, hardpoints
    {"cli", "blender"},            # the clients: the sod command; the Blender add-on
]
"""The layers, bottom first: a folder of ``sodschema/`` per entry."""


def _folder(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else ""


def _module(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = ["sodschema", *rel.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[str, list[str], int]]:
    """The package modules ``path`` imports at run time: (module, names taken from it, line);
    imports only for type checkers are left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for n in ast.walk(node))
    here = _module(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    found = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("sodschema"):
                continue
            names = [a.name for a in node.names]
            submodules = [n for n in names if _is_module(f"{target}.{n}")]
            for n in submodules:
                found.append((f"{target}.{n}", [], node.lineno))
            rest = [n for n in names if n not in submodules]
            if rest or not submodules:
                found.append((target, rest, node.lineno))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("sodschema"):
                    found.append((alias.name, [], node.lineno))
        elif isinstance(node, ast.Call) and ast.unparse(node.func) == "importlib.import_module":
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.JoinedStr):
                text = "".join(v.value for v in arg.values if isinstance(v, ast.Constant))
                if text.startswith("sodschema.") and text.endswith("."):  # any module of that package
                    folder = PACKAGE.joinpath(*text.split(".")[1:-1])
                    found.extend((text + p.stem, [], node.lineno) for p in sorted(folder.glob("[!_]*.py")))
    return found


def _is_module(dotted: str) -> bool:
    rel = Path(*dotted.split(".")[1:])
    return (PACKAGE / rel).with_suffix(".py").exists() or (PACKAGE / rel / "__init__.py").exists()


def _rank(module: str) -> int:
    parts = module.split(".")
    if len(parts) < 2 or not (PACKAGE / parts[1]).is_dir():
        return -1  # the package's own face (sodschema/__init__.py, __main__.py)
    return next(i for i, layer in enumerate(LAYERS) if parts[1] in layer)


def _sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_every_folder_is_a_layer_and_every_module_is_in_a_folder():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    declared = set().union(*LAYERS)
    assert folders == declared, (sorted(folders - declared), sorted(declared - folders))
    loose = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert loose == ["__init__.py", "__main__.py"], loose


def test_each_layer_imports_only_its_own_and_those_below():
    wrong = []
    for path in _sources():
        here = _module(path)
        if _rank(here) < 0:
            continue  # the package's face: names the public names of every layer
        for target, _, line in _imports(path):
            if _rank(target) < 0 and target == "sodschema" and not _takes_only_version(path, line):
                wrong.append(f"{path.relative_to(TOP)}:{line} imports the package's face")
            elif _rank(target) > _rank(here):
                wrong.append(f"{path.relative_to(TOP)}:{line} imports {target}")
    assert wrong == []


def _takes_only_version(path: Path, line: int) -> bool:
    return all(names == ["__version__"] for target, names, at in _imports(path) if at == line and target == "sodschema")


def test_no_module_imports_a_private_name_of_another():
    wrong = []
    for path in _sources():
        for target, names, line in _imports(path):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private and target != _module(path):
                wrong.append(f"{path.relative_to(TOP)}:{line} takes {', '.join(private)} from {target}")
            if target.rsplit(".", 1)[-1].startswith("_") and not _same_folder(target, _module(path)):
                wrong.append(f"{path.relative_to(TOP)}:{line} imports the private module {target}")
    assert wrong == []


def _same_folder(a: str, b: str) -> bool:
    return a.rsplit(".", 1)[0] == b.rsplit(".", 1)[0] or a.rsplit(".", 1)[0] == b


def test_no_cycle_between_modules():
    """Run-time imports, at module level or inside functions alike, form no cycle."""
    graph: dict[str, set[str]] = {}
    for path in _sources():
        here = _module(path)
        graph.setdefault(here, set())
        for target, _, _ in _imports(path):
            if target != here and target != "sodschema":
                graph[here].add(target)
    cycles = []
    state: dict[str, int] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(trail[trail.index(nxt):] + [node, nxt]) if nxt in trail else f"{node} -> {nxt}")
            elif nxt not in state:
                visit(nxt, trail + [node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert cycles == []


def test_the_import_reader_finds_what_a_module_takes(tmp_path):
    probe = PACKAGE / "semantics" / "probe_for_test.py"
    assert not probe.exists()
    text = ("from ..format.tree import node_tree\nif TYPE_CHECKING:\n    from .scene import Role\n"
            "from .validate import _hidden\nfrom ..game import check\n")
    probe.write_text(text, encoding="utf-8")
    try:
        assert _imports(probe) == [("sodschema.format.tree", ["node_tree"], 1),
                                   ("sodschema.semantics.validate", ["_hidden"], 4),
                                   ("sodschema.game.check", [], 5)]
        assert _rank("sodschema.game.check") > _rank(_module(probe))
    finally:
        probe.unlink()


def test_nothing_below_the_command_line_prints():
    clients = LAYERS[-1]
    printing = []
    for path in _sources():
        if _folder(path) in clients or _folder(path) == "":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                printing.append(f"{path.relative_to(TOP)}:{node.lineno}")
    assert printing == []


def test_commands_hold_no_domain_logic():
    """A command parses its arguments, calls the library and words the result: it walks no
    mesh, group or face of the model itself (that belongs to a layer below)."""
    reaching = re.compile(r"\b(sod|node|mesh|group|material|channel)\.(vertex_lighting_groups|faces|vertices|"
                          r"texcoords|textures|texture|assimilation_texture|lighting_model|local_transform|keys)\b")
    found = []
    for path in sorted((PACKAGE / "cli" / "commands").glob("*.py")):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if reaching.search(line) and not line.lstrip().startswith("#"):
                found.append(f"{path.relative_to(TOP)}:{number}: {line.strip()}")
    assert found == []


def test_no_field_description_names_a_version():
    """A field's version words come from its condition (docs derive them from the version
    set), so a description never names a version itself."""
    from sodschema.derived.docs import layout
    from sodschema.format.versions import VERSIONS

    names = "|".join(re.escape(v.name) for v in sorted(VERSIONS, key=lambda v: -len(v.name)))
    version_word = re.compile(rf"(?<![\d.])({names})(?![\d])")
    naming = [f"{rt.name}.{f.name}: {f.doc}" for rt in layout() for f in rt.fields if version_word.search(f.doc or "")]
    assert naming == []


def test_every_command_returns_a_named_exit_status():
    """Exit statuses come from ``sodschema/cli/exits.py``: no command returns a bare number."""
    bare = []
    for path in sorted((PACKAGE / "cli").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and (node.name.startswith("run") or node.name == "_execute"):
                for ret in ast.walk(node):
                    if isinstance(ret, ast.Return) and ret.value is not None and any(
                            isinstance(c, ast.Constant) and type(c.value) is int for c in ast.walk(ret.value)):
                        bare.append(f"{path.relative_to(TOP)}:{ret.lineno}: {ast.unparse(ret)}")
    assert bare == []


def test_the_version_table_is_read_through_one_name():
    """No module keeps a copy of the version table's tuples (``from .versions import SUPPORTED``):
    each reads ``versions.TABLE`` (or a function of ``versions`` that does), so a new row, a test's
    made-up version included, is one replacement of ``TABLE``."""
    copies = []
    for path in _sources():
        for target, names, line in _imports(path):
            if target == "sodschema.format.versions" and {"SUPPORTED", "VERSIONS", "TABLE"} & set(names):
                copies.append(f"{path.relative_to(TOP)}:{line} takes {', '.join(names)}")
    assert copies == []


def test_one_type_of_path_argument():
    """``PathLike`` is defined once (``sodschema/base/paths.py``) and imported everywhere else."""
    defined = [f"{path.relative_to(TOP)}" for path in _sources()
               if re.search(r"^PathLike\s*=", path.read_text(encoding="utf-8"), re.M)]
    assert defined == ["sodschema/base/paths.py"]


def test_walkers_look_through_wrappers_by_the_base_not_by_rules_of_their_own():
    """A walker passes a wrapper it does not care about through ``Walker.through``; no module
    writes a rule that only visits the construct inside."""
    found = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and re.fullmatch(r"_\w*through\w*", node.name):
                found.append(f"{path.relative_to(TOP)}:{node.lineno}: {node.name}")
    assert found == []
