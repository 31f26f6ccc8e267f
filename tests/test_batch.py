"""The shared batch runner: failures reported and skipped, outputs planned safely, pools."""

from __future__ import annotations

import argparse
import io
import os

from sodschema import SodError, load
from sodschema.cli.commands import _batch
from sodschema.cli.commands._batch import Task, add_batch_arguments, run_batch, write_output


def _args(argv, *, outputs=".out"):
    parser = argparse.ArgumentParser()
    add_batch_arguments(parser, outputs=outputs)
    return parser.parse_args(argv)


def _name_and_pid(task: Task) -> str:
    if task.path.read_bytes().startswith(b"bad"):
        raise SodError("bad content", path="nodes[0]")
    return f"{task.path.name} {os.getpid()}"


def _copy_upper(task: Task) -> int:
    return write_output(task, task.path.read_bytes().upper())


def _bug(task: Task) -> None:
    raise ZeroDivisionError("oops")


def _files(tmp_path, n, bad=()):
    paths = []
    for i in range(n):
        p = tmp_path / f"f{i:02}.sod"
        p.write_bytes(b"bad" if i in bad else b"good")
        paths.append(p)
    return paths


def test_failing_file_is_reported_and_the_batch_goes_on(tmp_path, capsys):
    _files(tmp_path, 4, bad={1})
    status = run_batch("t", _args([str(tmp_path), str(tmp_path / "none*.sod")], outputs=None), _name_and_pid)
    out, err = capsys.readouterr()
    assert status == 1
    assert [line.split()[0] for line in out.splitlines()] == ["f00.sod", "f02.sod", "f03.sod"]
    assert "sod t: " + str(tmp_path / "f01.sod") + ": bad content [at nodes[0]]" in err
    assert "none*.sod: no file matches" in err
    assert "5 inputs, 3 ok, 2 failed" in err


def test_all_good_exits_zero_and_single_file_prints_no_summary(tmp_path, capsys):
    (path,) = _files(tmp_path, 1)
    assert run_batch("t", _args([str(path)], outputs=None), _name_and_pid) == 0
    assert capsys.readouterr().err == ""


def test_pool_runs_in_other_processes_and_keeps_input_order(tmp_path, capsys):
    _files(tmp_path, 6, bad={2})
    assert run_batch("t", _args([str(tmp_path), "--jobs", "2"], outputs=None), _name_and_pid) == 1
    out, err = capsys.readouterr()
    rows = [line.split() for line in out.splitlines()]
    assert [r[0] for r in rows] == ["f00.sod", "f01.sod", "f03.sod", "f04.sod", "f05.sod"]
    assert all(int(r[1]) != os.getpid() for r in rows)
    assert "f02.sod: bad content" in err


def test_unexpected_exception_is_a_reported_failure_not_a_crash(tmp_path, capsys):
    _files(tmp_path, 2)
    assert run_batch("t", _args([str(tmp_path)], outputs=None), _bug) == 1
    err = capsys.readouterr().err
    assert err.count("internal error ZeroDivisionError: oops") == 2


def test_outputs_beside_inputs_into_a_folder_and_to_a_named_file(tmp_path, capsys):
    a, b = _files(tmp_path, 2)
    assert run_batch("t", _args([str(a), str(b)]), _copy_upper, suffix=".out") == 0
    assert (tmp_path / "f00.out").read_bytes() == b"GOOD"
    out_dir = tmp_path / "outdir"
    assert run_batch("t", _args([str(a), str(b), "-o", str(out_dir) + os.sep]), _copy_upper, suffix=".out") == 0
    assert sorted(p.name for p in out_dir.iterdir()) == ["f00.out", "f01.out"]
    named = tmp_path / "named.bin"
    assert run_batch("t", _args([str(a), "-o", str(named)]), _copy_upper, suffix=".out") == 0
    assert named.read_bytes() == b"GOOD"


def test_output_never_replaces_an_input_unless_forced(tmp_path, capsys):
    (a,) = _files(tmp_path, 1)
    assert run_batch("t", _args([str(a), "-o", str(a)]), _copy_upper, suffix=".sod") == 1
    assert a.read_bytes() == b"good"
    assert "is an input; refusing to overwrite it (use --force)" in capsys.readouterr().err
    assert run_batch("t", _args([str(a), "-o", str(a), "--force"]), _copy_upper, suffix=".sod") == 0
    assert a.read_bytes() == b"GOOD"


def test_an_o_file_named_for_another_format_is_a_usage_error_even_with_force(tmp_path, capsys):
    (a,) = _files(tmp_path, 1)
    assert run_batch("t", _args([str(a), "-o", str(a), "--force"]), _copy_upper, suffix=".out") == 2
    assert "a .sod name says SOD, but this writes .out files; name it .out" in capsys.readouterr().err
    assert a.read_bytes() == b"good"
    assert run_batch("t", _args([str(a), "-o", str(tmp_path / "x.png")]), _copy_upper, suffix=".out",
                     writes=(".png",)) == 0  # a suffix the command says it writes


def test_two_inputs_writing_one_output_the_second_fails(tmp_path, capsys):
    (tmp_path / "x").mkdir()
    (tmp_path / "y").mkdir()
    (tmp_path / "x" / "s.sod").write_bytes(b"one")
    (tmp_path / "y" / "s.sod").write_bytes(b"two")
    out_dir = tmp_path / "o"
    status = run_batch("t", _args([str(tmp_path / "x"), str(tmp_path / "y"), "-o", str(out_dir) + os.sep]), _copy_upper,
                       suffix=".out")
    assert status == 1
    assert (out_dir / "s.out").read_bytes() == b"ONE"
    assert "is already written for" in capsys.readouterr().err


def test_o_naming_a_file_with_several_inputs_is_a_usage_error(tmp_path, capsys):
    a, b = _files(tmp_path, 2)
    existing = tmp_path / "exists.txt"
    existing.write_text("keep")
    assert run_batch("t", _args([str(a), str(b), "-o", str(existing)]), _copy_upper, suffix=".out") == 2
    assert existing.read_text() == "keep"


def test_progress_bar_only_on_a_terminal(tmp_path, capsys, monkeypatch):
    _files(tmp_path, _batch.PROGRESS_FROM)

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    monkeypatch.setattr(_batch.sys, "stderr", tty)
    assert run_batch("t", _args([str(tmp_path)], outputs=None), _name_and_pid) == 0
    assert f"] {_batch.PROGRESS_FROM}/{_batch.PROGRESS_FROM} " in tty.getvalue()
    assert tty.getvalue().endswith("\r\x1b[K" + f"sod t: {_batch.PROGRESS_FROM} inputs, "
                                   f"{_batch.PROGRESS_FROM} ok, 0 failed\n")
    quiet = Tty()
    monkeypatch.setattr(_batch.sys, "stderr", quiet)
    assert run_batch("t", _args([str(tmp_path), "--no-progress"], outputs=None), _name_and_pid) == 0
    assert "[" not in quiet.getvalue()


def test_sod_errors_survive_the_trip_from_a_worker(tmp_path, capsys):
    examples = os.path.join(os.path.dirname(__file__), "..", "examples", "shuttle.sod")
    assert load(examples).version == "1.8"
    bad = tmp_path / "bad.sod"
    bad.write_bytes(b"not a sod file at all")
    assert run_batch("t", _args([str(bad), examples, "-j", "2"], outputs=None), _load_version) == 1
    out, err = capsys.readouterr()
    assert out.strip() == "1.8"
    assert "bad.sod" in err and "not a SOD file" in err


def _load_version(task: Task) -> str:
    return load(task.path).version


def test_an_output_named_like_an_existing_file_but_for_case_replaces_that_file(tmp_path, capsys):
    """Windows and macOS compare names without case, so ``s.out`` beside ``S.OUT`` is that file:
    refused without ``--force``, and with it written under the existing name, never as a second
    file (which Linux would otherwise make)."""
    (a,) = _files(tmp_path, 1)
    existing = tmp_path / "F00.OUT"
    existing.write_bytes(b"old")
    assert run_batch("t", _args([str(a)]), _copy_upper, suffix=".out") == 1
    assert f"{tmp_path / 'f00.out'} (as F00.OUT) exists; refusing to replace it (use --force)" in capsys.readouterr().err
    assert run_batch("t", _args([str(a), "--force"]), _copy_upper, suffix=".out") == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["F00.OUT", "f00.sod"] and existing.read_bytes() == b"GOOD"
    named = tmp_path / "f00.Out"  # an -o file, too
    assert run_batch("t", _args([str(a), "-o", str(named), "--force"]), _copy_upper, suffix=".out") == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["F00.OUT", "f00.sod"]
