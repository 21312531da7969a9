"""Staged output folders: replaced whole, checked before the work, nothing left behind on failure."""

import os
import stat

import pytest

from lasersim.errors import ConfigError
from lasersim.output_folder import default_mode, staged_file, staged_output_folder


def test_an_existing_folder_is_replaced_whole(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "comparison.json").write_text("an older run")
    with staged_output_folder(out, {"metrics.json", "comparison.json"}) as staging:
        assert staging.parent == tmp_path and staging.name.startswith(".out.")
        (staging / "metrics.json").write_text("new")
    assert [p.name for p in out.iterdir()] == ["metrics.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failure_leaves_the_folder_and_removes_the_parents_it_made(tmp_path):
    out = tmp_path / "a" / "b" / "c" / "o"
    with pytest.raises(RuntimeError):
        with staged_output_folder(out, ()):
            raise RuntimeError("the work failed")
    assert list(tmp_path.iterdir()) == []
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "x").write_text("old")
    with pytest.raises(RuntimeError), staged_output_folder(kept, {"x"}):
        raise RuntimeError("again")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"] and (kept / "x").read_text() == "old"


def test_the_folder_gets_ordinary_permissions(tmp_path):
    with staged_output_folder(tmp_path / "out", ()):
        pass
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == default_mode(0o777)
    old = os.umask(0o027)
    try:
        assert default_mode() == 0o640 and default_mode(0o777) == 0o750
    finally:
        os.umask(old)


def test_a_symlink_to_a_folder_is_followed(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (real / "old").write_text("x")
    link = tmp_path / "link"
    link.symlink_to(real)
    with staged_output_folder(link, {"old", "new"}) as staging:
        (staging / "new").write_text("y")
    assert link.is_symlink() and [p.name for p in real.iterdir()] == ["new"]


@pytest.mark.parametrize("case", ["under a file", "is a file", "dangling symlink", "under /proc", "under /sys"])
def test_unwritable_targets_fail_before_the_block_runs(tmp_path, case):
    """Cases that fail for root too (permission bits do not stop root)."""
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "dir")
    out = {
        "under a file": tmp_path / "file" / "out",
        "is a file": tmp_path / "file",
        "dangling symlink": tmp_path / "dangling",
        "under /proc": "/proc/lasersim-test/out",
        "under /sys": "/sys/lasersim-test",
    }[case]
    ran = []
    with pytest.raises(ConfigError, match="--out"):
        with staged_output_folder(out, ()):
            ran.append(True)
    assert not ran
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "file"]


def test_a_folder_with_files_the_command_does_not_write_is_refused_not_deleted(tmp_path, monkeypatch):
    (tmp_path / "notes.txt").write_text("the user's")
    monkeypatch.chdir(tmp_path)
    for out in (".", tmp_path):
        with pytest.raises(ConfigError, match="holds notes.txt, which this command does not write"):
            with staged_output_folder(out, {"metrics.json"}):
                raise AssertionError("the work must not start")
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]
    (tmp_path / "empty").mkdir()
    with staged_output_folder(tmp_path / "empty", {"metrics.json"}) as staging:
        (staging / "metrics.json").write_text("{}")
    assert [p.name for p in (tmp_path / "empty").iterdir()] == ["metrics.json"]


def test_a_staged_file_replaces_its_target_only_when_whole_and_checked(tmp_path):
    target = tmp_path / "table.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), staged_file(target) as stream:
        stream.write("half")
        raise RuntimeError("interrupted")

    def refuse(path):
        assert path.read_text() == "new"  # the check sees the complete temporary file
        raise ValueError("does not read back")

    with pytest.raises(ValueError), staged_file(target, check=refuse) as stream:
        stream.write("new")
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
    with staged_file(target, binary=True) as stream:
        stream.write(b"new")
    assert target.read_bytes() == b"new" and (target.stat().st_mode & 0o777) == default_mode()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
