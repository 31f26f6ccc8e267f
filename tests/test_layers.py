"""The architecture, read off the folders: each folder of ``sodschema/`` is one layer, a module
imports only its own folder and the layers below, no two modules import each other round in a
circle, no module reaches for another module's private name, nothing below the command line
prints, and field descriptions carry no version words of their own."""

from __future__ import annotations

import ast
import re
import shutil
from pathlib import Path

import pytest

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


def _folder(path: Path, root: Path = PACKAGE) -> str:
    rel = path.relative_to(root)
    return rel.parts[0] if len(rel.parts) > 1 else ""


def _module(path: Path, root: Path = PACKAGE) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = ["sodschema", *rel.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


UNREAD = "(an import whose module cannot be read from the source)"
"""The target of a dynamic import whose module name the reader cannot work out: always wrong
below the package's face, since the layer rules cannot be checked for it."""

_IMPORTERS = {"importlib.import_module", "importlib.__import__", "__import__", "builtins.__import__",
              "runpy.run_module"}
"""Every function that imports a module by its name, under its full name."""

_WILD = "\0"
"""A part of a module name only known at run time, in the patterns :func:`_strings` gives."""


class _Reader:
    """What one source file imports, by every way Python has: the statements, and calls of
    ``importlib.import_module`` (relative names with ``package=`` too) and ``__import__``,
    under any name they are imported as; the module names such calls take are worked out from
    string constants, f-strings and ``+``, module names (``__name__``, ``__package__``) and
    variables bound to strings (or looping over a tuple of them)."""

    def __init__(self, path: Path, root: Path) -> None:
        self.path, self.root = path, root
        self.tree = ast.parse(path.read_text(encoding="utf-8"))
        self.here = _module(path, root)
        self.package = self.here if path.name == "__init__.py" else self.here.rsplit(".", 1)[0]
        self.typing_only: set[int] = set()
        for node in ast.walk(self.tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                self.typing_only.update(id(n) for n in ast.walk(node))
        self.parents = {child: node for node in ast.walk(self.tree) for child in ast.iter_child_nodes(node)}
        self.scopes: dict[int, dict[str, list[str] | None]] = {}
        self.aliases = self._aliases()

    # names -------------------------------------------------------------------------------

    def _aliases(self) -> dict[str, str]:
        """Each name an import binds, and the dotted name it stands for (``np`` -> ``numpy``,
        ``load`` -> ``importlib.import_module``, ``scene`` -> ``sodschema.semantics.scene``)."""
        aliases: dict[str, str] = {}
        for node in ast.walk(self.tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.asname:
                        aliases[a.asname] = a.name
                    else:
                        first = a.name.split(".")[0]
                        aliases[first] = first
            elif isinstance(node, ast.ImportFrom):
                base = self._absolute(node.module or "", node.level)
                for a in node.names:
                    aliases[a.asname or a.name] = f"{base}.{a.name}" if base else a.name
        return aliases

    def _absolute(self, name: str, level: int, package: str | None = None) -> str:
        if not level:
            return name
        parts = (package if package is not None else self.package).split(".")
        base = parts[: len(parts) - (level - 1)]
        return ".".join(base + ([name] if name else []))

    def dotted(self, node: ast.AST) -> str | None:
        """``sys.stdout.write`` -> ``sys.stdout.write``, through the import aliases; calls of
        ``getattr(x, "name")`` and of the importers with a readable name included."""
        if isinstance(node, ast.Name):
            return self.aliases.get(node.id, node.id)
        if isinstance(node, ast.Attribute):
            base = self.dotted(node.value)
            return f"{base}.{node.attr}" if base else None
        if isinstance(node, ast.Call):
            if self.dotted(node.func) == "getattr" and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant):
                base = self.dotted(node.args[0])
                return f"{base}.{node.args[1].value}" if base else None
            targets = self._call_targets(node)
            if targets and len(targets) == 1 and UNREAD not in targets:
                return targets[0]
        return None

    def _scope_of(self, node: ast.AST) -> ast.AST:
        """The innermost function (or the module) a node is in."""
        while node in self.parents:
            node = self.parents[node]
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                return node
        return self.tree

    def _bindings(self, scope: ast.AST) -> dict[str, list[str] | None]:
        """Names a scope binds to a string (or a tuple of strings), or loops over them: their
        values; ``None`` for a name also bound to anything else (an argument, any other value)."""
        if id(scope) in self.scopes:
            return self.scopes[id(scope)]
        bound: dict[str, list[str] | None] = {}
        self.scopes[id(scope)] = bound

        def bind(target: ast.AST, values: list[str] | None) -> None:
            if isinstance(target, ast.Name):
                old = bound.get(target.id, [])
                bound[target.id] = None if values is None or old is None else old + values

        if not isinstance(scope, ast.Module):
            for arg in ast.walk(scope.args):  # type: ignore[attr-defined]
                if isinstance(arg, ast.arg):
                    bound[arg.arg] = None
        todo = list(ast.iter_child_nodes(scope))
        while todo:
            node = todo.pop()
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue  # a scope of its own
            if isinstance(node, ast.Assign):
                for target in node.targets:
                    bind(target, self._constants(node.value, scope))
            elif isinstance(node, (ast.AnnAssign, ast.AugAssign, ast.NamedExpr)):
                bind(node.target, None)
            elif isinstance(node, (ast.For, ast.comprehension)):
                bind(node.target, self._constants(node.iter, scope, iterate=True))
            todo.extend(ast.iter_child_nodes(node))
        return bound

    def _constants(self, node: ast.AST, scope: ast.AST, *, iterate: bool = False) -> list[str] | None:
        strings = (ast.Tuple, ast.List, ast.Set)
        if isinstance(node, strings) and all(isinstance(e, ast.Constant) and isinstance(e.value, str)
                                             for e in node.elts):
            return [e.value for e in node.elts] if iterate else []  # type: ignore[attr-defined]
        if iterate and isinstance(node, ast.Name):
            return self._module_tuple(node.id)  # a loop over a module's tuple of names
        if not iterate and isinstance(node, ast.Constant) and isinstance(node.value, str):
            return [node.value]
        return None

    def _module_tuple(self, name: str) -> list[str] | None:
        for node in self.tree.body:
            if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
                return self._constants(node.value, self.tree, iterate=True)
        return None

    def _values(self, name: str, at: ast.AST) -> list[str] | None:
        scope = self._scope_of(at)
        bound = self._bindings(scope)
        if name not in bound and scope is not self.tree:
            bound = self._bindings(self.tree)
        return bound.get(name)

    def _strings(self, node: ast.AST | None) -> list[str]:
        """The module names an expression may give, as patterns (:data:`_WILD` where a part is
        only known at run time)."""
        if node is None:
            return [_WILD]
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return [node.value]
        if isinstance(node, ast.Name) and node.id in ("__name__", "__package__"):
            return [self.here if node.id == "__name__" else self.package]
        if ast.unparse(node) == "__spec__.parent":
            return [self.package]
        if isinstance(node, ast.Name) and self._values(node.id, node):
            return list(self._values(node.id, node) or [])
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
            return [a + b for a in self._strings(node.left) for b in self._strings(node.right)]
        if isinstance(node, ast.JoinedStr):
            out = [""]
            for part in node.values:
                pieces = [part.value] if isinstance(part, ast.Constant) else self._strings(
                    part.value if isinstance(part, ast.FormattedValue) else None)
                out = [a + b for a in out for b in pieces]
            return out
        return [_WILD]

    # imports -----------------------------------------------------------------------------

    def _call_targets(self, node: ast.Call) -> list[str]:
        """The package modules a call of an importer imports (:data:`UNREAD` for one it
        cannot tell); ``[]`` for any other call, or a module outside the package."""
        function = self.dotted(node.func)
        if function not in _IMPORTERS:
            return []
        keywords = {k.arg: k.value for k in node.keywords}
        names = self._strings(node.args[0] if node.args else keywords.get("name"))
        if function.endswith("import_module") or function == "runpy.run_module":
            package = node.args[1] if len(node.args) > 1 else keywords.get("package")
            packages = self._strings(package) if package is not None else [""]
            levels = [0]
        else:
            level = node.args[4] if len(node.args) > 4 else keywords.get("level")
            levels = [level.value] if isinstance(level, ast.Constant) else [0] if level is None else [-1]
            packages = [self.package]
        targets = []
        for name in names:
            for package in packages:
                for level in levels:
                    dots = len(name) - len(name.lstrip("."))
                    if level < 0 or (dots or level) and _WILD in package:
                        targets.append(UNREAD)
                    elif dots:
                        targets.extend(self._matching(self._absolute(name[dots:], dots, package)))
                    elif level:
                        targets.extend(self._matching(self._absolute(name, level, package)))
                    else:
                        targets.extend(self._matching(name))
        return targets

    def _matching(self, pattern: str) -> list[str]:
        if _WILD not in pattern:
            return [pattern] if pattern.split(".")[0] == "sodschema" else []
        fixed = pattern.split(_WILD)[0]
        if not (fixed.startswith("sodschema") or "sodschema.".startswith(fixed)):
            return []  # a module of another package
        if not fixed.startswith("sodschema."):
            return [UNREAD]
        wild = "(?:(?<=\\.)[A-Za-z0-9]\\w*|(?<!\\.)\\w*)(?:\\.[A-Za-z0-9]\\w*)*"  # not into private modules
        regex = re.compile("".join(re.escape(p) if i % 2 == 0 else wild
                                   for i, p in enumerate(_interleave(pattern.split(_WILD)))))
        found = [m for m in _all_modules(self.root) if regex.fullmatch(m)]
        return found or [UNREAD]

    def imports(self) -> list[tuple[str, list[str], int]]:
        """The package modules the file imports at run time: (module, names taken from it,
        line); imports only for type checkers are left out."""
        found = []
        for node in ast.walk(self.tree):
            if id(node) in self.typing_only:
                continue
            if isinstance(node, ast.ImportFrom):
                target = self._absolute(node.module or "", node.level)
                if not target.startswith("sodschema"):
                    continue
                names = [a.name for a in node.names]
                submodules = [n for n in names if _is_module(f"{target}.{n}", self.root)]
                for n in submodules:
                    found.append((f"{target}.{n}", [], node.lineno))
                rest = [n for n in names if n not in submodules]
                if rest or not submodules:
                    found.append((target, rest, node.lineno))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("sodschema"):
                        found.append((alias.name, [], node.lineno))
            elif isinstance(node, ast.Call):
                found.extend((target, [], node.lineno) for target in self._call_targets(node))
        return found


def _interleave(parts: list[str]) -> list[str]:
    out: list[str] = []
    for i, part in enumerate(parts):
        if i:
            out.append(_WILD)
        out.append(part)
    return out


_READERS: dict[tuple[Path, Path, int], _Reader] = {}


def _reader(path: Path, root: Path) -> _Reader:
    """The reader of one source file (read once while the file stays as it is)."""
    key = (path, root, path.stat().st_mtime_ns)
    if key not in _READERS:
        _READERS[key] = _Reader(path, root)
    return _READERS[key]


def _imports(path: Path, root: Path = PACKAGE) -> list[tuple[str, list[str], int]]:
    return _reader(path, root).imports()


def _all_modules(root: Path) -> list[str]:
    return sorted(_module(p, root) for p in root.rglob("*.py"))


def _is_module(dotted: str, root: Path = PACKAGE) -> bool:
    rel = Path(*dotted.split(".")[1:])
    return (root / rel).with_suffix(".py").exists() or (root / rel / "__init__.py").exists()


def _rank(module: str, root: Path = PACKAGE) -> int:
    parts = module.split(".")
    if module == UNREAD:
        return len(LAYERS)  # above every layer: wrong wherever it is met
    if len(parts) < 2 or not (root / parts[1]).is_dir():
        return -1  # the package's own face (sodschema/__init__.py, __main__.py)
    return next(i for i, layer in enumerate(LAYERS) if parts[1] in layer)


def _sources(root: Path = PACKAGE) -> list[Path]:
    return sorted(root.rglob("*.py"))


# --------------------------------------------------------------------------------------------
# the rules, each a function of the package folder (the package, or a test's copy of it)


def layer_breaches(root: Path = PACKAGE, paths: list[Path] | None = None) -> list[str]:
    """Imports of a layer above, of a peer (another folder of the same layer), or of the
    package's face (but its ``__version__``), and imports that cannot be read."""
    wrong = []
    for path in paths or _sources(root):
        here = _module(path, root)
        if _rank(here, root) < 0:
            continue  # the package's face: names the public names of every layer
        where = f"{path.relative_to(root.parent)}"
        for target, names, line in _imports(path, root):
            if target == "sodschema":
                if names != ["__version__"]:
                    wrong.append(f"{where}:{line} imports the package's face")
            elif _rank(target, root) > _rank(here, root):
                wrong.append(f"{where}:{line} imports {target}")
            elif _rank(target, root) == _rank(here, root) and target.split(".")[1] != here.split(".")[1]:
                wrong.append(f"{where}:{line} imports its peer {target}")
    return wrong


def private_breaches(root: Path = PACKAGE, paths: list[Path] | None = None) -> list[str]:
    """Private names taken from another module: by import, as a module's attribute
    (``scene._levels``, ``getattr(scene, "_levels")``), or a private module of another folder."""
    wrong = []
    for path in paths or _sources(root):
        reader = _reader(path, root)
        here, where = reader.here, f"{path.relative_to(root.parent)}"
        for target, names, line in reader.imports():
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private and target != here:
                wrong.append(f"{where}:{line} takes {', '.join(private)} from {target}")
            if target.rsplit(".", 1)[-1].startswith("_") and not _same_folder(target, here):
                wrong.append(f"{where}:{line} imports the private module {target}")
        for node in ast.walk(reader.tree):
            if isinstance(node, (ast.Attribute, ast.Call)):
                name = reader.dotted(node)
                if not name or not name.startswith("sodschema."):
                    continue
                owner, _, attr = name.rpartition(".")
                if (attr.startswith("_") and not attr.startswith("__") and owner != here
                        and _is_module(owner, root)):
                    wrong.append(f"{where}:{node.lineno} reaches for {attr} of {owner}")
    return sorted(set(wrong))


def _same_folder(a: str, b: str) -> bool:
    return a.rsplit(".", 1)[0] == b.rsplit(".", 1)[0] or a.rsplit(".", 1)[0] == b


def import_cycles(root: Path = PACKAGE, paths: list[Path] | None = None) -> list[str]:
    """Run-time imports, at module level or inside functions alike, that go round in a circle."""
    graph: dict[str, set[str]] = {}
    for path in paths or _sources(root):
        here = _module(path, root)
        graph.setdefault(here, set())
        for target, _, _ in _imports(path, root):
            if target != here and target != "sodschema" and target != UNREAD:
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
    return cycles


_OUTPUT = ("print", "builtins.print", "sys.stdout", "sys.stderr", "sys.__stdout__", "sys.__stderr__",
           "pprint.pprint", "pprint.pp", "traceback.print_exc", "traceback.print_exception",
           "traceback.print_stack", "traceback.print_tb", "traceback.print_last")
"""What writes to the terminal, by its full name (and anything below the streams: ``.write``)."""

_BY_DESCRIPTOR = ("os.write", "os.fdopen", "open", "io.open", "builtins.open", "os.dup", "os.dup2")
"""Functions that write to (or open) a file descriptor: the terminal's when given 1 or 2."""


def output_below_the_clients(root: Path = PACKAGE, paths: list[Path] | None = None) -> list[str]:
    """Everything below the clients (the command line, the add-on) that writes to the
    terminal, however it is written."""
    clients = LAYERS[-1]
    found = []
    for path in paths or _sources(root):
        if _folder(path, root) in clients or _folder(path, root) == "":
            continue
        reader = _reader(path, root)
        where = f"{path.relative_to(root.parent)}"
        for node in ast.walk(reader.tree):
            if not isinstance(node, (ast.Name, ast.Attribute, ast.Call)):
                continue
            name = reader.dotted(node.func if isinstance(node, ast.Call) else node) or ""
            if isinstance(node, ast.Call) and name in _BY_DESCRIPTOR:
                first = node.args[0] if node.args else None
                if isinstance(first, ast.Constant) and first.value in (1, 2, "/dev/stdout", "/dev/stderr", "/dev/tty"):
                    found.append(f"{where}:{node.lineno}: {ast.unparse(node)}")
            elif not isinstance(node, ast.Call) and any(name == o or name.startswith(o + ".") for o in _OUTPUT):
                if isinstance(node, ast.Name) and node.id != "print" and node.id not in reader.aliases:
                    continue
                found.append(f"{where}:{node.lineno}: {ast.unparse(node)}")
    return sorted(set(found))


def test_every_folder_is_a_layer_and_every_module_is_in_a_folder():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    declared = set().union(*LAYERS)
    assert folders == declared, (sorted(folders - declared), sorted(declared - folders))
    loose = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert loose == ["__init__.py", "__main__.py"], loose


def test_each_layer_imports_only_its_own_and_those_below():
    assert layer_breaches() == []


def test_no_module_takes_a_private_name_of_another():
    assert private_breaches() == []


def test_no_cycle_between_modules():
    assert import_cycles() == []


def test_nothing_below_the_clients_writes_to_the_terminal():
    assert output_below_the_clients() == []


# --------------------------------------------------------------------------------------------
# every way around the rules, planted in a copy of the package: each rule finds it


@pytest.fixture
def copy(tmp_path) -> Path:
    """A copy of the package's sources, to plant modules in (never the package itself, which
    other test processes read at the same time)."""
    target = tmp_path / "sodschema"
    shutil.copytree(PACKAGE, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return target


PLANTED = [
    # (rule, where the planted module goes, its source, what the rule must say)
    ("layers", "semantics/probe.py", "import sodschema.game.modcheck\n", "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "from ..game import modcheck\n", "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "import importlib\nimportlib.import_module('sodschema.game.modcheck')\n",
     "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "import importlib\nimportlib.import_module('.modcheck', package='sodschema.game')\n",
     "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "import importlib\nimportlib.import_module('..game.odf', __package__)\n",
     "imports sodschema.game.odf"),
    ("layers", "semantics/probe.py", "from importlib import import_module as load\nload('sodschema.game.odf')\n",
     "imports sodschema.game.odf"),
    ("layers", "semantics/probe.py", "__import__('sodschema.game.modcheck')\n", "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "__import__('game.modcheck', globals(), None, ['x'], 2)\n",
     "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "import builtins\nbuiltins.__import__('sodschema.game')\n", "imports sodschema.game"),
    ("layers", "semantics/probe.py", "import importlib\nimportlib.import_module('sodschema.' + 'game.zfs')\n",
     "imports sodschema.game.zfs"),
    ("layers", "semantics/probe.py", "import importlib\nWHICH = 'sodschema.game.tga'\nimportlib.import_module(WHICH)\n",
     "imports sodschema.game.tga"),
    ("layers", "semantics/probe.py", "import importlib\ndef f(n):\n    return importlib.import_module(f'sodschema.game.{n}')\n",
     "imports sodschema.game.modcheck"),
    ("layers", "semantics/probe.py", "import importlib\ndef f(n):\n    return importlib.import_module(n)\n",
     f"imports {UNREAD}"),
    ("layers", "semantics/probe.py", "import runpy\nrunpy.run_module('sodschema.cli')\n", "imports sodschema.cli"),
    ("layers", "semantics/probe.py", "from sodschema import Sod\n", "imports the package's face"),
    ("layers", "cli/commands/probe.py", "from ...blender import ui\n", "imports its peer sodschema.blender.ui"),
    ("layers", "blender/probe.py", "import importlib\nimportlib.import_module('sodschema.cli')\n",
     "imports its peer sodschema.cli"),
    ("layers", "preview/probe.py", "from ..gltf import export\n", "imports its peer sodschema.gltf.export"),
    ("layers", "gltf/probe.py", "from ..preview.picture import render\n", "imports its peer sodschema.preview.picture"),
    ("private", "semantics/probe.py", "from .checks import _hidden\n", "takes _hidden from sodschema.semantics.checks"),
    ("private", "semantics/probe.py", "from . import scene\nscene._levels\n", "reaches for _levels of sodschema.semantics.scene"),
    ("private", "semantics/probe.py", "import sodschema.semantics.scene\nsodschema.semantics.scene._levels(None)\n",
     "reaches for _levels of sodschema.semantics.scene"),
    ("private", "semantics/probe.py", "from . import scene as s\ngetattr(s, '_levels')\n",
     "reaches for _levels of sodschema.semantics.scene"),
    ("private", "semantics/probe.py", "import importlib\nimportlib.import_module('sodschema.semantics.scene')._levels\n",
     "reaches for _levels of sodschema.semantics.scene"),
    ("private", "game/probe.py", "from ..cli.commands import _batch\n", "imports the private module sodschema.cli.commands._batch"),
    ("output", "semantics/probe.py", "print('x')\n", "print"),
    ("output", "semantics/probe.py", "import sys\nsys.stdout.write('x')\n", "sys.stdout"),
    ("output", "semantics/probe.py", "import sys\nsys.stderr.write('x')\n", "sys.stderr"),
    ("output", "semantics/probe.py", "import sys\nsys.__stdout__.write('x')\n", "sys.__stdout__"),
    ("output", "semantics/probe.py", "import sys as system\nsystem.stdout.flush()\n", "system.stdout"),
    ("output", "semantics/probe.py", "from sys import stderr\nstderr.write('x')\n", "stderr"),
    ("output", "semantics/probe.py", "import sys\ngetattr(sys, 'stdout').write('x')\n", "getattr(sys, 'stdout')"),
    ("output", "semantics/probe.py", "import os\nos.write(1, b'x')\n", "os.write(1, b'x')"),
    ("output", "semantics/probe.py", "import os\nos.fdopen(2, 'w').write('x')\n", "os.fdopen(2, 'w')"),
    ("output", "semantics/probe.py", "open(1, 'w').write('x')\n", "open(1, 'w')"),
    ("output", "semantics/probe.py", "from builtins import print as say\nsay('x')\n", "say"),
    ("output", "semantics/probe.py", "import traceback\ntraceback.print_exc()\n", "traceback.print_exc"),
    ("cycle", "semantics/probe.py", "from . import probe_back\n", "sodschema.semantics.probe -> sodschema.semantics.probe_back"),
]

RULES = {"layers": layer_breaches, "private": private_breaches, "output": output_below_the_clients,
         "cycle": import_cycles}


@pytest.mark.parametrize("case", PLANTED, ids=[f"{c[0]}: {c[2].strip()}" for c in PLANTED])
def test_each_rule_finds_every_way_around_it(copy, case):
    rule, where, source, says = case
    planted = [copy / where]
    planted[0].write_text(source, encoding="utf-8")
    if rule == "cycle":
        planted.append(planted[0].with_name("probe_back.py"))
        planted[1].write_text("from . import probe\n", encoding="utf-8")
    assert RULES[rule](copy, [copy / "semantics" / "scene.py"]) == []  # a module that keeps the rule
    found = RULES[rule](copy, planted)  # the rule, on the planted module alone (the package's test reads all)
    assert found and all("probe" in f for f in found), found
    assert any(says in f for f in found), found


def test_the_rules_read_a_copy_as_they_read_the_package(copy):
    """The copy keeps every rule, as the package does: the planted modules alone break them."""
    assert layer_breaches(copy) == layer_breaches() == []


def test_the_import_reader_finds_what_a_module_takes(copy):
    probe = copy / "semantics" / "probe_for_test.py"
    probe.write_text("from ..format.tree import node_tree\nif TYPE_CHECKING:\n    from .scene import Role\n"
                     "from .checks import _hidden\nfrom ..game import modcheck\n", encoding="utf-8")
    assert _imports(probe, copy) == [("sodschema.format.tree", ["node_tree"], 1),
                                     ("sodschema.semantics.checks", ["_hidden"], 4),
                                     ("sodschema.game.modcheck", [], 5)]
    assert _rank("sodschema.game.modcheck", copy) > _rank(_module(probe, copy), copy)


def test_the_rules_read_the_package_without_writing_into_it():
    before = sorted((p, p.stat().st_mtime_ns) for p in PACKAGE.rglob("*.py"))
    layer_breaches(), private_breaches(), import_cycles(), output_below_the_clients()
    assert sorted((p, p.stat().st_mtime_ns) for p in PACKAGE.rglob("*.py")) == before


def test_commands_hold_no_domain_logic():
    """A command parses its arguments, calls the library and words the result: it walks no
    mesh, group or face of the model itself (that belongs to a layer below)."""
    reaching = re.compile(r"\b(sod|node|mesh|group|material|channel)\.(vertex_lighting_groups|faces|vertices|"
                          r"texcoords|textures|texture|assimilation_texture|lighting_model|local_transform|keys|polygons)\b")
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
