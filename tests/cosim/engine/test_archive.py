"""Tests of cosim.engine.archive: the safe extraction of untrusted archives."""

import os
from pathlib import Path

import pytest
from zip_archives import make_zip

from cosim.engine.archive import safe_extract
from cosim.errors import ArchiveError, UnsafeArchiveError


@pytest.mark.parametrize(
    ("member", "reason"),
    [
        ("../evil.txt", "outside the extraction folder"),
        ("resources/../../evil.txt", "outside the extraction folder"),
        ("/etc/evil.txt", "absolute path"),
        ("C:/evil.txt", "absolute path"),
    ],
)
def test_safe_extract_refuses_escaping_members(tmp_path, member, reason):
    archive = make_zip(tmp_path / "a.ssp", {"SystemStructure.ssd": b"<x/>", member: b"boom"})
    with pytest.raises(UnsafeArchiveError, match=reason):
        safe_extract(archive, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert not (tmp_path / "evil.txt").exists()


def test_safe_extract_refuses_symlink(tmp_path):
    archive = make_zip(tmp_path / "a.ssp", {"a": b"1"}, symlink="resources/link")
    with pytest.raises(UnsafeArchiveError, match="symbolic link"):
        safe_extract(archive, tmp_path / "out")


def test_safe_extract_refuses_absurd_size(tmp_path):
    archive = make_zip(tmp_path / "bomb.ssp", {"zeros.bin": bytes(20_000_000)})
    assert archive.stat().st_size < 100_000
    with pytest.raises(UnsafeArchiveError, match="would unpack to 20000000 bytes"):
        safe_extract(archive, tmp_path / "out", max_bytes=10_000_000)


def test_safe_extract_refuses_too_many_members(tmp_path):
    archive = make_zip(tmp_path / "many.ssp", {f"f{i}": b"" for i in range(20)})
    with pytest.raises(UnsafeArchiveError, match="20 members, at most 10"):
        safe_extract(archive, tmp_path / "out", max_members=10)


def test_safe_extract_rejects_nonmake_zip(tmp_path):
    (tmp_path / "x.ssp").write_text("hello")
    with pytest.raises(ArchiveError, match="not a readable zip archive"):
        safe_extract(tmp_path / "x.ssp", tmp_path / "out")


def test_safe_extract_extracts_normal_archive(tmp_path):
    members = {"SystemStructure.ssd": b"<x/>", "resources/a.fmu": b"1"}
    archive = make_zip(tmp_path / "ok.ssp", members)
    out = safe_extract(archive, tmp_path / "out")
    assert (out / "resources" / "a.fmu").read_bytes() == b"1"
    assert not os.path.islink(out / "resources" / "a.fmu")


def test_an_fmu_is_extracted_once_per_content(toys, tmp_path):
    import shutil

    from cosim.engine.instance import extracted

    fmu = Path(toys["CosimToyGain"])
    first = extracted(fmu)
    assert extracted(fmu) == first and (first / "modelDescription.xml").is_file()
    copy = tmp_path / "copy.fmu"
    shutil.copyfile(fmu, copy)
    assert extracted(copy) == first  # same bytes, same folder
    assert extracted(Path(toys["CosimToyStep"])) != first
    shutil.rmtree(first)  # a folder removed behind the cache's back is extracted again
    assert extracted(fmu) == first and (first / "modelDescription.xml").is_file()
