"""``sod generate`` and the seeded draws under it: reproducible, parseable, safe to run twice."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import strategies as st

import sodschema
from sodschema.cli import main
from sodschema.cli.commands.generate import file_name
from sodschema.derived.strategies import seeded_examples, sod_files
from sodschema.format.versions import SUPPORTED
from test_strategies import _validator, plausibility_problems

REPO = Path(__file__).resolve().parents[1]


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_seeded_examples_are_reproducible_and_distinct_with_a_key():
    first = seeded_examples(sod_files("1.8", max_nodes=2), 12, 7, key=lambda b: b)
    again = seeded_examples(sod_files("1.8", max_nodes=2), 12, 7, key=lambda b: b)
    other = seeded_examples(sod_files("1.8", max_nodes=2), 12, 8, key=lambda b: b)
    assert first == again and len(set(first)) == 12
    assert first != other
    assert seeded_examples(st.integers(), 0, 1) == []
    assert sorted(seeded_examples(st.booleans(), 2, 1, key=bool)) == [False, True]
    with pytest.raises(ValueError, match="2 distinct examples, not 3"):
        seeded_examples(st.booleans(), 3, 1, key=bool)


def test_generate_counts_one_file_as_one_and_refuses_a_file_name_for_the_folder(tmp_path, capsys):
    assert main(["generate", "-n", "1", "--seed", "3", str(tmp_path / "one")]) == 0
    out = capsys.readouterr().out
    assert "wrote 1 plausible SOD 1.8 file (" in out and " 1 bytes" not in out
    assert main(["generate", "-n", "1", "--seed", "3", str(tmp_path / "one")]) == 1
    assert "exists (1 of the 1 name); refusing to overwrite" in capsys.readouterr().err
    assert main(["generate", "-n", "1", "--seed", "3", str(tmp_path / "ship.sod")]) == 2
    assert "ship.sod: names a file, but OUTDIR is the folder the generated files go into" in capsys.readouterr().err
    assert not (tmp_path / "ship.sod").exists()


def test_generate_writes_n_plausible_files_that_parse_and_pass_the_checks(tmp_path, capsys):
    out = tmp_path / "made" / "here"
    assert main(["generate", "-n", "12", "--seed", "7", "--version", "1.8", str(out)]) == 0
    assert "wrote 12 plausible SOD 1.8 files" in capsys.readouterr().out
    files = _files(out)
    assert list(files) == [file_name("1.8", True, 7, i, 12) for i in range(12)]
    assert len(set(files.values())) == 12
    validate = _validator()
    for name, data in files.items():
        sod = sodschema.parse(data)
        assert sod.version == "1.8"
        assert sodschema.build(sod) == data
        assert plausibility_problems(sod) == [], name
        if validate is not None:
            assert [f for f in validate(sod) if f.severity == "error"] == [], name


def test_the_same_seed_gives_the_same_bytes_and_another_seed_others(tmp_path):
    for folder, seed in (("a", "7"), ("b", "7"), ("c", "8")):
        assert main(["generate", "-n", "6", "--seed", seed, "--version", "1.93", "--structural",
                     str(tmp_path / folder)]) == 0
    a, b, c = (_files(tmp_path / f) for f in "abc")
    assert a == b
    assert list(a) != list(c) and set(a.values()) != set(c.values())
    assert all(name.startswith("sod-1.93-structural-seed7-") for name in a)


def test_the_bytes_do_not_depend_on_the_process(tmp_path):
    """Hash randomisation (set order, dict order of str keys) must not leak into the files."""
    for folder, hash_seed in (("x", "0"), ("y", "12345")):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        done = subprocess.run([sys.executable, "-m", "sodschema", "generate", "-n", "5", "--seed", "3",
                               "--version", "any", str(tmp_path / folder)],
                              capture_output=True, text=True, env=env, cwd=REPO, timeout=300)
        assert done.returncode == 0, done.stderr
    assert _files(tmp_path / "x") == _files(tmp_path / "y")


def test_structural_files_parse_and_use_what_the_plausible_level_never_does(tmp_path):
    assert main(["generate", "-n", "20", "--seed", "1", "--version", "1.6", "--structural", str(tmp_path)]) == 0
    sods = [sodschema.parse(data) for data in _files(tmp_path).values()]
    assert all(s.version == "1.6" for s in sods)
    assert any(plausibility_problems(s) for s in sods)


def test_existing_files_are_not_overwritten_unless_forced(tmp_path, capsys):
    args = ["generate", "-n", "3", "--seed", "2", str(tmp_path)]
    assert main(args) == 0
    victim = tmp_path / file_name("1.8", True, 2, 1, 3)
    victim.write_bytes(b"mine")
    capsys.readouterr()
    assert main(args) == 1
    assert "refusing to overwrite" in capsys.readouterr().err
    assert victim.read_bytes() == b"mine"
    assert main([*args, "--force"]) == 0
    assert sodschema.parse(victim.read_bytes())
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_version_any_and_size_knobs(tmp_path):
    assert main(["generate", "-n", "30", "--seed", "5", "--version", "any", "--max-nodes", "1",
                 "--max-vertices", "2", str(tmp_path)]) == 0
    sods = [sodschema.parse(data) for data in _files(tmp_path).values()]
    assert len({s.version for s in sods}) > 1 and {s.version for s in sods} <= set(SUPPORTED)
    assert all(len(s.nodes) == 1 for s in sods)
    assert all(len(n.mesh.vertices) <= 2 for s in sods for n in s.nodes if n.mesh is not None)


def test_impossible_requests_are_usage_errors(tmp_path, capsys):
    assert main(["generate", "-n", "2", "--max-nodes", "0", str(tmp_path)]) == 2
    assert "root node" in capsys.readouterr().err
    assert main(["generate", "-n", "-1", str(tmp_path)]) == 2
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit):
        main(["generate", "--version", "1.3", str(tmp_path)])


def test_without_hypothesis_the_command_says_what_to_install(tmp_path):
    script = ("import sys; sys.modules['hypothesis'] = None\n"  # import hypothesis now fails
              "from sodschema.cli import main\n"
              f"sys.exit(main(['generate', '-n', '1', {str(tmp_path / 'out')!r}]))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert done.returncode == 1
    assert "python3 -m pip install '.[generate]'" in done.stderr  # as the README writes it
    assert not (tmp_path / "out").exists()
    helped = subprocess.run([sys.executable, "-c", script.replace("'generate', '-n', '1'", "'--help'")],
                            capture_output=True, text=True, cwd=REPO, timeout=120)
    assert helped.returncode == 0 and "generate" in helped.stdout  # sod --help works without it
