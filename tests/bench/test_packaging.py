"""Issue 13, "Packaging": the station files and profiles ship with the package and are named without a path,
and another distribution's top-level ``fixtures`` is found at start-up and named in one sentence."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from bench.cli.app import main
from bench.config.station import STATIONS_DIR, profile_file, station_file
from bench.errors import ConfigError
from fixtures import PROFILES_DIR

ROOT = Path(__file__).resolve().parents[2]


def test_the_station_files_and_profiles_are_package_data():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["fixtures"]
    assert {"stations/*.toml", "profiles/*.toml"} <= set(data)
    assert sorted(STATIONS_DIR.glob("*.toml")) and STATIONS_DIR.parent == PROFILES_DIR.parent


@pytest.mark.parametrize("value", ["emulated", "emulated.toml", "fixtures/stations/emulated.toml"])
def test_a_packaged_station_is_found_by_name_or_by_its_checkout_path_from_any_folder(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)  # not the checkout: the README's relative path does not exist here
    assert station_file(value) == STATIONS_DIR / "emulated.toml"


def test_a_file_in_the_current_folder_wins_over_a_packaged_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "uneven_faces").write_text("")
    assert profile_file("uneven_faces") == Path("uneven_faces")
    assert profile_file("uneven_faces.toml") == PROFILES_DIR / "uneven_faces.toml"


def test_a_name_that_is_neither_a_file_nor_packaged_lists_the_packaged_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"does not exist, nor is it the name of a packaged station \(.*emulated"):
        station_file("emulatd")
    with pytest.raises(ConfigError, match="uneven_faces"):
        profile_file("some/where/uneven_faces.toml")  # another folder's file is not the packaged one


def test_a_run_takes_a_packaged_profile_by_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["record", "--emulate", "--auto", "--quiet", "--duration", "0.2", "--profile", "uneven_faces",
                 "-o", "runs"]) == 0
    serial = tomllib.loads((PROFILES_DIR / "uneven_faces.toml").read_text())["unit"]["serial"]
    assert [p.name.endswith(serial) for p in (tmp_path / "runs").iterdir()] == [True]


def test_bench_check_takes_a_packaged_station_by_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["check", "--station", "emulated"]) == 0
    assert "answered as expected" in capsys.readouterr().out


def _bench_with_path_first(folder: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, timeout=60,
                          cwd=cwd or folder, env=env)


def _fake_fixtures(folder: Path) -> Path:
    fake = folder / "fixtures"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('"""A testing package that happens to be called fixtures."""\n'
                                      "class Fixture:\n    pass\n")
    return fake


def test_another_fixtures_first_on_pythonpath_is_named_with_the_remedy(tmp_path):
    fake = _fake_fixtures(tmp_path / "lib")
    (tmp_path / "elsewhere").mkdir()
    proc = _bench_with_path_first(fake.parent, "run", "six-position", "--emulate", "--auto",
                                  cwd=tmp_path / "elsewhere")
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "'fixtures'" in proc.stderr and str(fake) in proc.stderr
    assert "PYTHONPATH" in proc.stderr and "virtual environment" not in proc.stderr


def test_a_fixtures_folder_in_the_current_folder_is_named_with_the_remedy_that_works(tmp_path):
    """Review 13a #11: under python -m the current folder comes first; a new virtual environment would not help."""
    fake = _fake_fixtures(tmp_path)
    proc = _bench_with_path_first(tmp_path, "run", "six-position", "--emulate", "--auto")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert f"a folder named 'fixtures' in the current folder ({fake}) shadows the bench's" in proc.stderr
    assert "run the `bench` script instead, or change to another folder" in proc.stderr
    version = _bench_with_path_first(tmp_path, "--version")
    assert version.returncode == 0 and version.stdout.startswith("adcs-bench "), version.stderr


def test_a_foreign_package_written_over_ours_is_told_by_what_it_lacks(tmp_path):
    """pip writes a second distribution's fixtures/ into the same site-packages folder as ours: the place is
    right, the content is not."""
    (tmp_path / "fixtures").mkdir()
    (tmp_path / "fixtures" / "__init__.py").write_text("class Fixture:\n    pass\n")
    code = ("import sys; from pathlib import Path; import bench.own_packages as o\n"
            f"sys.path.insert(0, {str(tmp_path)!r}); o.HOME = Path({str(tmp_path)!r})\n"
            "o.MARKERS = {'fixtures': 'PROFILES_DIR'}; print(o.foreign_package())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert "not the bench's" in proc.stdout and "virtual environment" in proc.stdout, proc.stderr


def test_our_own_packages_pass_the_check():
    proc = subprocess.run([sys.executable, "-c", "import bench.own_packages as o; print(o.foreign_package())"],
                          capture_output=True, text=True, timeout=60, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.strip() == "None", proc.stderr
