"""Missing, unreadable, malformed and hostile input files exit 2, naming the option and the path,
and nothing is ever written outside an extraction folder (fmu_build.host.archive).

The hostile archives are real FMUs and SSPs (the C FMUs of the session) with one entry
added: an absolute path, or a path that climbs out with '..', each aimed at a file of the
test's temporary folder that must not appear.
"""
from __future__ import annotations

import os
import re
import shutil
import zipfile
from pathlib import Path

import pytest

from fmu_build.host.archive import ArchiveError, check_archive, extract, inside
from fmu_build.host.master import CoSimError, CoSimulation
from fmu_build.host.ssp import read_ssp, write_ssp

LOOP = [("ctrl.theta", "plant.theta"), ("plant.y", "ctrl.y")]     # the scalar loop's connections
from ptes import cli


def _status(argv, capsys) -> tuple[int, str]:
    rc = cli.main([str(a) for a in argv])
    return rc, capsys.readouterr().err


def _with_entry(src: Path, dst: Path, name: str, data: bytes = b"escaped") -> Path:
    """A copy of the archive ``src`` with one more entry ``name``."""
    shutil.copy(src, dst)
    with zipfile.ZipFile(dst, "a") as z:
        z.writestr(zipfile.ZipInfo(name), data)
    return dst


@pytest.fixture
def targets(tmp_path):
    """Entry names aimed outside any folder under the temporary root: absolute and '..'."""
    absolute = tmp_path / "absolute_escape.txt"
    up = "../" * (len(Path(os.path.realpath(tmp_path)).parts) + 2)      # past the root, then down
    climb = up + str(tmp_path / "climb_escape.txt").lstrip("/")
    return {"absolute": (str(absolute), absolute), "climb": (climb, tmp_path / "climb_escape.txt")}


def test_missing_unreadable_and_malformed_inputs_exit_2(c_fmu_dir, tmp_path, capsys):
    ctrl, plant = c_fmu_dir / "PTESController.fmu", c_fmu_dir / "DelayedQuadraticMap.fmu"
    folder = tmp_path / "a_folder.fmu"
    folder.mkdir()
    text = tmp_path / "text.fmu"
    text.write_text("not a zip")
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no modelDescription.xml here")
    cases = [
        (["cosim", "--controller", tmp_path / "missing.fmu", "--plant", plant],
         f"--controller {tmp_path / 'missing.fmu'}: no such file"),
        (["cosim", "--controller", ctrl, "--plant", folder], f"--plant {folder}: is a folder"),
        (["cosim", "--controller", text, "--plant", plant], f"--controller {text}: not a zip archive"),
        (["cosim", "--controller", empty, "--plant", plant],
         f"--controller {empty}: no readable modelDescription.xml"),
        (["cosim", "--ssp", tmp_path / "missing.ssp"], f"--ssp {tmp_path / 'missing.ssp'}: no such file"),
        (["cosim", "--ssp", text], f"--ssp {text}: not a zip archive"),
        (["cosim", "--ssp", empty], f"--ssp {empty}: has no SystemStructure.ssd"),
        (["fmu", "verify", text], f"FILE.fmu {text}: not a zip archive"),
        (["fmu", "verify", ctrl, "--ref", folder], f"--ref {folder}: is a folder"),
    ]
    for argv, words in cases:
        rc, err = _status(argv + ["--quiet"] * (argv[0] == "cosim"), capsys)
        assert rc == 2 and words in err and "Traceback" not in err, (argv, err)


def test_resume_file_that_is_not_a_table_exits_2(tmp_path, capsys):
    out = tmp_path / "s.csv"
    out.write_bytes(b"\xff\xfe\x00binary")
    rc, err = _status(["sweep", "scalar", "--vary", "a=0.3;0.5", "--out", out, "--resume", "--quiet"],
                      capsys)
    assert rc == 2 and f"--resume {out}: cannot be read as a sweep table" in err
    assert out.read_bytes() == b"\xff\xfe\x00binary"                    # left as it was


@pytest.mark.parametrize("kind", ["absolute", "climb"])
def test_hostile_fmu_is_refused_everywhere(kind, c_fmu_dir, tmp_path, targets, capsys):
    name, target = targets[kind]
    ctrl = _with_entry(c_fmu_dir / "PTESController.fmu", tmp_path / "evil.fmu", name)
    plant = c_fmu_dir / "DelayedQuadraticMap.fmu"
    why = "is an absolute path" if kind == "absolute" else "climbs out of the archive's folder"
    rc, err = _status(["cosim", "--controller", ctrl, "--plant", plant, "--t-end", "0.01", "--quiet"],
                      capsys)
    assert rc == 2 and f"--controller {ctrl}: refused: the entry {name!r} {why}" in err, err
    rc, err = _status(["fmu", "verify", ctrl], capsys)
    assert rc == 2 and f"FILE.fmu {ctrl}: refused" in err, err
    with pytest.raises(CoSimError, match=re.escape(f"ctrl: {ctrl}: refused")):       # the API
        CoSimulation({"ctrl": ctrl, "plant": plant}, [("ctrl.theta", "plant.theta"),
                                                      ("plant.y", "ctrl.y")])
    with pytest.raises(ArchiveError, match="refused"):
        extract(ctrl, tmp_path / "unpacked")
    assert not (tmp_path / "unpacked").exists() or not any((tmp_path / "unpacked").iterdir())
    ssp = write_ssp(tmp_path / "evil.ssp", {"ctrl": ctrl, "plant": plant},   # a hostile FMU inside
                    LOOP)
    rc, err = _status(["cosim", "--ssp", ssp, "--t-end", "0.01", "--quiet"], capsys)
    assert rc == 2 and "refused" in err and "Traceback" not in err, err
    assert not target.exists()


@pytest.mark.parametrize("kind", ["absolute", "climb"])
def test_hostile_ssp_is_refused(kind, c_fmu_dir, tmp_path, targets, capsys):
    name, target = targets[kind]
    good = write_ssp(tmp_path / "good.ssp", {"ctrl": c_fmu_dir / "PTESController.fmu",
                                             "plant": c_fmu_dir / "DelayedQuadraticMap.fmu"}, LOOP)
    ssp = _with_entry(good, tmp_path / "evil.ssp", name)
    rc, err = _status(["cosim", "--ssp", ssp, "--t-end", "0.01", "--quiet"], capsys)
    assert rc == 2 and f"--ssp {ssp}: refused: the entry {name!r}" in err, err
    assert not target.exists()


def test_ssp_component_outside_the_archive_is_refused(c_fmu_dir, tmp_path, capsys):
    good = write_ssp(tmp_path / "good.ssp", {"ctrl": c_fmu_dir / "PTESController.fmu",
                                             "plant": c_fmu_dir / "DelayedQuadraticMap.fmu"}, LOOP)
    shutil.copy(c_fmu_dir / "PTESController.fmu", tmp_path / "outside.fmu")
    for source in ("../outside.fmu", str(tmp_path / "outside.fmu"), "resources/none.fmu"):
        bad = tmp_path / "bad.ssp"
        with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
            for item in zin.infolist():
                data = zin.read(item)
                if item.filename == "SystemStructure.ssd":
                    data = data.replace(b'source="resources/PTESController.fmu"',
                                        f'source="{source}"'.encode())
                zout.writestr(item, data)
        with pytest.raises(ArchiveError, match=re.escape(f"component 'ctrl' has source {source!r}")):
            read_ssp(bad)
        rc, err = _status(["cosim", "--ssp", bad, "--t-end", "0.01", "--quiet"], capsys)
        assert rc == 2 and f"--ssp {bad}: component 'ctrl'" in err, err


def test_extraction_checks_every_target(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    (root / "link").symlink_to(tmp_path)                       # a link that leads outside
    assert inside(root, "a/b.txt") == (root / "a" / "b.txt").resolve()
    assert inside(root, "link/x.txt") is None and inside(root, "../x.txt") is None
    archive = tmp_path / "a.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("link/x.txt", "through the link")
    check_archive("--x", archive)                              # the name alone is fine ...
    with pytest.raises(ArchiveError, match="would be written outside"):
        extract(archive, root, "--x")                          # ... its target is not
    assert not (tmp_path / "x.txt").exists()


def test_cosim_set_suggests_the_variable(c_fmu_dir, capsys):
    rc, err = _status(["cosim", "--controller", c_fmu_dir / "PTESController.fmu", "--plant",
                       c_fmu_dir / "DelayedQuadraticMap.fmu", "--set", "ctrl.T_sta=45",
                       "--t-end", "0.01", "--quiet"], capsys)
    assert rc == 2 and "has no variable 'T_sta' (did you mean 'T_star'?)" in err, err
    rc, err = _status(["cosim", "--controller", c_fmu_dir / "PTESController.fmu", "--plant",
                       c_fmu_dir / "DelayedQuadraticMap.fmu", "--set", "ctl.T_star=45",
                       "--t-end", "0.01", "--quiet"], capsys)
    assert rc == 2 and "unknown instance 'ctl' in parameter ctl.T_star (did you mean 'ctrl'?)" in err
