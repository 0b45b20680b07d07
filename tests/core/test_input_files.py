"""What may be imported: core.filesystem.check_vmt_file / vmt_files refuse everything else."""

from __future__ import annotations

from pathlib import Path

import pytest

from source_phong_addon.core.errors import SourcePhongError
from source_phong_addon.core.filesystem import check_vmt_file, vmt_files

REPO = Path(__file__).resolve().parents[2]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"


def bad_inputs(tmp: Path) -> dict[str, tuple[Path, str]]:
    """name -> (path, the words its error must contain)"""
    (tmp / "readme.txt").write_text("Read me first.\nThese are materials.\n")
    (tmp / "texture.vtf").write_bytes(b"VTF\x00\x07\x00\x00\x00" + bytes(64))
    (tmp / "garbage.vmt").write_bytes(bytes(range(256)) * 4)
    (tmp / "prose.vmt").write_text("this is not a material at all\n")
    (tmp / "empty.vmt").write_bytes(b"")
    (tmp / "noext").write_text('"VertexLitGeneric" { }\n')
    (tmp / "empty_folder").mkdir()
    return {
        "readme": (tmp / "readme.txt", "not a .vmt"),
        "vtf": (tmp / "texture.vtf", "not a .vmt"),
        "garbage": (tmp / "garbage.vmt", "binary data"),
        "prose": (tmp / "prose.vmt", "does not start like a material"),
        "empty": (tmp / "empty.vmt", "empty file"),
        "no extension": (tmp / "noext", "no extension"),
        "missing": (tmp / "missing" / "x.vmt", "no such file"),
        "empty folder": (tmp / "empty_folder", "no .vmt files"),
    }


@pytest.mark.parametrize("case", ["readme", "vtf", "garbage", "prose", "empty", "no extension", "missing",
                                  "empty folder"])
def test_bad_inputs_are_refused_naming_the_file(tmp_path, case):
    path, words = bad_inputs(tmp_path)[case]
    with pytest.raises(SourcePhongError) as info:
        vmt_files([path])
    assert words in str(info.value) and str(path) in str(info.value)


def test_an_empty_path_is_not_the_working_directory():
    with pytest.raises(SourcePhongError, match="empty path"):
        vmt_files([""])


def test_every_sample_is_accepted_and_folders_list_their_vmts():
    samples = sorted(SAMPLE_DIR.rglob("*.vmt"))
    assert [check_vmt_file(p) for p in samples] == samples
    assert vmt_files([SAMPLE_DIR]) == samples


def test_quoted_commented_and_utf16_materials_are_accepted(tmp_path):
    (tmp_path / "a.vmt").write_text('// a comment\n\n"VertexLitGeneric"\n// another\n{\n}\n')
    (tmp_path / "b.vmt").write_text("patch{include x}")
    (tmp_path / "c.vmt").write_bytes(b"\xff\xfe" + 'LightmappedGeneric { }'.encode("utf-16-le"))
    (tmp_path / "d.vmt").write_bytes(b"\xef\xbb\xbfVertexLitGeneric\r\n{\r\n}\r\n")
    for name in "abcd":
        check_vmt_file(tmp_path / f"{name}.vmt")


def test_every_corpus_vmt_is_accepted():
    import os

    corpus = Path(os.environ.get("SOURCE_PHONG_CORPUS", REPO.parent / "shared" / "corpus" / "vmt"))
    if not corpus.is_dir():
        pytest.skip("the shared corpus (shared/corpus/vmt beside the repo) is not present")
    files = vmt_files([corpus])
    assert len(files) >= 100
