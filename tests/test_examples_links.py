"""`uuv-casadi examples DIR`: never written through a planted link, all or nothing per run.

A symbolic or hard link where an example file goes is replaced with ``--force`` (the file
it points to is never touched); a linked folder below DIR is one line and nothing is
written; a run that fails part-way (a rename or a write failing, Ctrl-C) leaves DIR
exactly as it was, so the next run without ``--force`` succeeds.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from uuv_casadi.cli import main
from uuv_casadi.errors import UserError
from uuv_casadi.scenario import examples
from uuv_casadi.scenario.examples import example_files, write_examples

ROOT = Path(__file__).resolve().parents[1]


def _snapshot(folder: Path) -> dict[str, object]:
    """Every path under `folder` (hidden ones too): its bytes, link target or 'dir'."""
    if not os.path.lexists(folder):
        return {}
    out: dict[str, object] = {}
    for path in sorted(folder.rglob("*")):
        key = str(path.relative_to(folder))
        if path.is_symlink():
            out[key] = ("link", os.readlink(path))
        elif path.is_dir():
            out[key] = "dir"
        else:
            out[key] = (path.read_bytes(), os.stat(path).st_nlink)
    return out


def _one_line_error(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uuv-casadi: error: "), err
    return err


def _outside(tmp_path: Path) -> Path:
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me\n")
    return outside


@pytest.mark.parametrize("link", ["symbolic", "hard"])
def test_a_linked_file_is_replaced_never_written_through(tmp_path, capsys, link):
    outside = _outside(tmp_path)
    target = tmp_path / "ex" / "models" / "mothership.yaml"
    target.parent.mkdir(parents=True)
    if link == "symbolic":
        target.symlink_to(outside)
    else:
        os.link(outside, target)
    _one_line_error(capsys, ["examples", str(tmp_path / "ex")])  # exists: not without --force
    assert main(["examples", str(tmp_path / "ex"), "--force"]) == 0
    assert outside.read_text() == "keep me\n" and os.stat(outside).st_nlink == 1
    assert not target.is_symlink() and os.stat(target).st_nlink == 1
    assert target.read_bytes() == (ROOT / "models" / "mothership.yaml").read_bytes()


@pytest.mark.parametrize("folder", ["configs", "models", "configs/scenarios"])
def test_a_linked_folder_is_refused_in_one_line_and_nothing_is_written(tmp_path, capsys, folder):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "ex"
    (out / folder).parent.mkdir(parents=True, exist_ok=True)
    (out / folder).symlink_to(elsewhere, target_is_directory=True)
    before = _snapshot(out)
    for force in ([], ["--force"]):
        err = _one_line_error(capsys, ["examples", str(out), *force])
        assert f"{out / folder}: is a symbolic link" in err
        assert list(elsewhere.iterdir()) == [] and _snapshot(out) == before


def test_a_linked_dir_itself_is_followed(tmp_path):
    """DIR is the user's own choice of place: a link there is where they want the files."""
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real, target_is_directory=True)
    write_examples(tmp_path / "link")
    assert {Path(p) for p in _snapshot(real) if not (real / p).is_dir()} == set(example_files())


def _failing_rename(monkeypatch, after: int, error: BaseException) -> None:
    """`os.rename` raising `error` on its call number `after` + 1 (earlier calls done)."""
    real, calls = os.rename, []

    def rename(source, target, *args, **kwargs):
        calls.append(target)
        if len(calls) == after + 1:
            raise error
        return real(source, target, *args, **kwargs)

    monkeypatch.setattr(examples.os, "rename", rename)


@pytest.mark.parametrize(
    "error", [OSError(errno.ENOSPC, "No space left on device"), KeyboardInterrupt()]
)
def test_a_run_failing_part_way_leaves_nothing(tmp_path, monkeypatch, error):
    out = tmp_path / "new" / "ex"  # neither folder exists yet
    for attempt in range(2):  # the escape: two failed runs left a partial set each
        with monkeypatch.context() as patch:
            _failing_rename(patch, after=10, error=error)
            with pytest.raises(type(error) if isinstance(error, KeyboardInterrupt) else UserError):
                write_examples(out)
        assert not (tmp_path / "new").exists(), attempt
    assert len(write_examples(out)) == len(example_files())  # then a run without --force


def test_a_forced_run_failing_part_way_restores_what_it_replaced(tmp_path, monkeypatch):
    outside = _outside(tmp_path)
    out = tmp_path / "ex"
    write_examples(out)
    edited = out / "configs" / "paper_docking.yaml"
    edited.write_text("mine\n")
    (out / "models" / "mothership.yaml").unlink()
    (out / "models" / "mothership.yaml").symlink_to(outside)
    os.unlink(out / "models" / "han2025_uuv.yaml")
    os.link(outside, out / "models" / "han2025_uuv.yaml")
    (out / "notes.txt").write_text("not ours\n")
    before = _snapshot(out)
    # the last rename fails: every other file was already replaced, and is put back
    _failing_rename(
        monkeypatch, after=2 * len(example_files()) - 1, error=OSError(errno.EIO, "I/O")
    )
    with pytest.raises(UserError, match=r"^cannot write .*: I/O$"):
        write_examples(out, force=True)
    assert _snapshot(out) == before and outside.read_text() == "keep me\n"


def test_a_write_failing_while_staging_leaves_nothing(tmp_path, monkeypatch):
    out = tmp_path / "ex"
    real, calls = examples.write_bytes, []

    def write_bytes(path, data, **kwargs):
        calls.append(path)
        if len(calls) == 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data, **kwargs)

    monkeypatch.setattr(examples, "write_bytes", write_bytes)
    with pytest.raises(UserError, match="No space left on device"):
        write_examples(out)
    assert not out.exists()


def test_a_folder_where_a_file_goes_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "ex"
    (out / "models" / "mothership.yaml").mkdir(parents=True)
    with pytest.raises(UserError, match=r"mothership\.yaml: it is a folder$"):
        write_examples(out, force=True)
    assert _snapshot(out) == {"models": "dir", "models/mothership.yaml": "dir"}
