"""The architecture, checked like the spec: the layers the README lists, the imports between
them, no printing below the command line, and descriptions whose version words are derived."""

from __future__ import annotations

import ast
import re
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent
PACKAGE = TOP / "sodschema"


def readme_layers() -> list[list[str]]:
    """The README's "Layout of the code": per layer, bottom first, the modules it names."""
    text = (TOP / "README.md").read_text(encoding="utf-8")
    section = text.split("## Layout of the code", 1)[1].split("\n## ", 1)[0]
    layers = []
    for item in re.split(r"\n- ", section)[1:]:
        names = re.findall(r"`([a-z_]+\.py|[a-z_]+/)`", item)
        layers.append([n for n in names if (PACKAGE / n).exists()])
    return layers


def _module_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return "commands/" if rel.parts[0] == "commands" else rel.name


def _imports(path: Path) -> list[tuple[str, int]]:
    """The package modules ``path`` imports (``name.py`` or ``commands/``), with line numbers;
    imports only for type checkers are left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for n in ast.walk(node))
    inside_commands = path.parent.name == "commands"
    found = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.level:
            base = node.module or ""
            up = node.level - (1 if inside_commands else 0)
            if inside_commands and up == 0:
                found.append(("commands/", node.lineno))
                continue
            if base:
                found.append((base.split(".")[0] + ".py" if base.split(".")[0] != "commands" else "commands/",
                              node.lineno))
            else:
                for alias in node.names:
                    if (PACKAGE / f"{alias.name}.py").exists():
                        found.append((f"{alias.name}.py", node.lineno))
                    elif alias.name != "__version__":  # the package's own version string: any layer
                        found.append(("__init__.py", node.lineno))
        elif isinstance(node, ast.Call) and ast.unparse(node.func) == "importlib.import_module":
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.JoinedStr) and "sodschema.commands." in ast.unparse(arg):
                found.append(("commands/", node.lineno))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("sodschema."):
                    found.append((alias.name.split(".")[1] + ".py", node.lineno))
    return found


def test_every_module_is_in_one_layer_of_the_readme():
    layers = readme_layers()
    assert len(layers) >= 5, layers
    listed = [m for layer in layers for m in layer]
    assert len(listed) == len(set(listed)), "a module listed twice"
    on_disk = {_module_of(p) for p in PACKAGE.rglob("*.py") if p.name != "__init__.py"}
    assert on_disk == set(listed), (sorted(on_disk - set(listed)), sorted(set(listed) - on_disk))


def test_each_layer_imports_only_its_own_and_those_below():
    rank = {m: i for i, layer in enumerate(readme_layers()) for m in layer}
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "__init__.py":
            continue  # the package's face: re-exports the public names of every layer
        here = _module_of(path)
        for target, line in _imports(path):
            if target == "__init__.py" or rank.get(target, -1) > rank[here]:
                wrong.append(f"{path.relative_to(TOP)}:{line} imports {target}")
    assert wrong == []


def test_the_layer_check_finds_an_upward_import(tmp_path):
    probe = tmp_path / "model.py"
    probe.write_text("from .tree import node_tree\nif TYPE_CHECKING:\n    from .scene import Role\n"
                     "from .validate import validate\n", encoding="utf-8")
    assert _imports(probe) == [("tree.py", 1), ("validate.py", 4)]


def test_nothing_below_the_command_line_prints():
    layers = readme_layers()
    cli = set(layers[-1])
    printing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if _module_of(path) in cli or path.name == "__init__.py":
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
    for path in sorted((PACKAGE / "commands").glob("*.py")):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if reaching.search(line) and not line.lstrip().startswith("#"):
                found.append(f"{path.relative_to(TOP)}:{number}: {line.strip()}")
    assert found == []


def test_no_field_description_names_a_version():
    """A field's version words come from its condition (docs derive them from the version
    set), so a description never names a version itself."""
    from sodschema.docs import layout
    from sodschema.versions import VERSIONS

    names = "|".join(re.escape(v.name) for v in sorted(VERSIONS, key=lambda v: -len(v.name)))
    version_word = re.compile(rf"(?<![\d.])({names})(?![\d])")
    naming = [f"{rt.name}.{f.name}: {f.doc}" for rt in layout() for f in rt.fields if version_word.search(f.doc or "")]
    assert naming == []
