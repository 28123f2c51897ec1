"""The data shipped in data/ are intact and documented."""

from pathlib import Path

import numpy as np
import pytest

from mcsensors import datasets

ROOT = Path(__file__).resolve().parents[1]


def test_data_dir_is_the_repository_folder():
    assert datasets.data_dir() == ROOT / "data"


def test_checksums_match():
    assert datasets.verify_checksums() == {}


def test_every_file_is_listed():
    listed = {line.split(maxsplit=1)[1].removeprefix("./")
              for line in (ROOT / "data" / "SHA256SUMS").read_text().splitlines() if line.strip()}
    present = {str(p.relative_to(ROOT / "data")) for p in (ROOT / "data").rglob("*")
               if p.is_file() and p.name not in ("SHA256SUMS", "README.md")}
    assert present == listed, "run `cd data && sha256sum ...` to update SHA256SUMS (see data/README.md)"


def test_each_dataset_has_provenance_and_license():
    folders = {p.parent for p in (ROOT / "data").rglob("*") if p.is_file()} - {ROOT / "data"}
    for d in folders:
        names = {p.name for p in d.iterdir()}
        assert "SOURCE.md" in names, f"{d} lacks SOURCE.md"
        assert any(n.startswith("LICENSE") for n in names), f"{d} lacks a license file"


def test_checksum_mismatch_is_reported(tmp_path, monkeypatch):
    (tmp_path / "a.txt").write_text("hello")
    (tmp_path / "SHA256SUMS").write_text("0" * 64 + "  ./a.txt\n" + "0" * 64 + "  ./gone.txt\n")
    monkeypatch.setenv("MCSENSORS_DATA", str(tmp_path))
    assert datasets.verify_checksums() == {"a.txt": "checksum differs", "gone.txt": "missing"}


def test_missing_data_dir_says_what_to_do(tmp_path, monkeypatch):
    monkeypatch.setenv("MCSENSORS_DATA", str(tmp_path / "nowhere"))
    monkeypatch.setattr(datasets, "__file__", str(tmp_path / "lib" / "mcsensors" / "datasets.py"))
    with pytest.raises(FileNotFoundError, match="make lab"):
        datasets.data_dir()


def test_xsens_loader():
    rec = datasets.load_imu_tk_xsens()
    assert rec.acc.shape == rec.gyro.shape == (51175, 3)
    assert abs((rec.t[-1] - rec.t[0]) - 511.7) < 1.0


def test_hcsr04_loader_reads_every_row():
    b = datasets.load_hcsr04_bench()
    assert b.reading.shape == b.truth.shape == (29,)
    assert b.truth[0] == pytest.approx(0.003175) and b.reading[0] == pytest.approx(0.0576)
    assert np.all(np.diff(b.truth) > 0)
    assert b.repeatability.tolist() == pytest.approx([0.5997, 0.5943, 0.5955, 0.5997, 0.5984])
    assert b.drift[3][-1] == pytest.approx(0.5983) and b.drift_minutes[3] == 5.0
