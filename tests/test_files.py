"""Outputs are written whole or not at all: a writer that fails half-way leaves the previous file and no debris;
a worker's local copy of a carried file is the file when it holds the same text, else a cached copy."""

from __future__ import annotations

import pytest

from hfvlab.files import atomic_write, atomic_write_text, local_copy


def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path):
    f = tmp_path / "report.md"
    atomic_write_text(f, "first version\n")

    def half(tmp):
        tmp.write_text("second ver")  # killed (here: an exception) before the end
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(f, half)
    assert f.read_text() == "first version\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md"]


def test_report_figures_and_tables_go_through_the_atomic_writer(tmp_path, monkeypatch):
    import hfvlab.files as files
    from hfvlab.document import Document
    from hfvlab.reproduction.verdicts import write_table1

    seen = []
    real = files.os.replace
    monkeypatch.setattr(files.os, "replace", lambda a, b: (seen.append(b.name), real(a, b)))
    doc = Document("t")
    doc.para("x")
    doc.write(tmp_path, "report")
    write_table1([], tmp_path)
    assert {"report.md", "report.html", "table1.csv", "table1.md"} <= set(seen)


def test_local_copy_is_the_file_itself_or_a_cached_copy(tmp_path, monkeypatch):
    (tmp_path / "tmp").mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    f = tmp_path / "vehicle.toml"
    f.write_text("a = 1\n")
    assert local_copy(str(f), "a = 1\n") == str(f)
    other = local_copy(str(f), "a = 2\n")  # different contents here: the carried text is used
    assert other != str(f) and other.endswith("vehicle.toml") and open(other).read() == "a = 2\n"
    gone = local_copy(str(tmp_path / "nowhere" / "vehicle.toml"), "a = 3\n")
    assert open(gone).read() == "a = 3\n" and str(tmp_path / "tmp") in gone
