"""make dist (fmu_src/packaging/dist.py): the wheel and the FMU release zip, installed and run.

The wheel is built from the project's build/ (make fmu), installed with --no-deps into a
throw-away venv that sees the test venv's packages through a .pth file (no network; the
test venv's own .pth files, its editable install among them, are not processed there),
and run from a folder outside the project.  The oracle of its run is the clone's run of
the pythonfmu edition: another FMU, built by another exporter.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from fmu_src.packaging import dist
from fmu_src.packaging.build import EDITIONS

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
#: What the core may require; what must never come with it.
CORE = {"fmpy", "numpy", "pandas", "orjson"}
HEAVY = {"ziglang", "pythonfmu", "pythonfmu3", "dask", "distributed", "matplotlib", "scipy"}


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(wheel, sdist, zip) of make dist, written into a temporary folder."""
    for e in EDITIONS:
        if not e.target(BUILD).is_file():
            pytest.skip(f"{e.target(BUILD)} not built: run 'make fmu' (make test does it)")
    dest = tmp_path_factory.mktemp("dist")
    assert dist.main(["--build", str(BUILD), "--dest", str(dest)]) == 0
    (wheel,) = dest.glob("*.whl")
    (sdist,) = dest.glob("*.tar.gz")
    (release,) = dest.glob("furuta-fmus-*.zip")
    return wheel, sdist, release


@pytest.fixture(scope="module")
def installed(made, tmp_path_factory):
    """A venv with the wheel installed (--no-deps); its packages' dependencies are the
    test venv's, seen through a .pth file."""
    venv = tmp_path_factory.mktemp("venv")
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120
    )
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(purelib, "test_venv.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(made[0])],
        check=True,
        timeout=300,
    )
    return venv, Path(purelib)


def _metadata(wheel: Path) -> str:
    with zipfile.ZipFile(wheel) as z:
        (name,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        return z.read(name).decode()


def _requirement_name(line: str) -> str:
    return re.match(r"[A-Za-z0-9._-]+", line).group(0).lower().replace("_", "-")


# -- the wheel ----------------------------------------------------------------------


def test_the_wheel_carries_every_built_file_as_package_data(made):
    wheel = made[0]
    with zipfile.ZipFile(wheel) as z:
        for relative in dist.built_files(BUILD):
            name = (dist.DATA_PACKAGE / relative).as_posix()
            assert z.read(name) == (BUILD / relative).read_bytes(), name
    names = {e.name for e in EDITIONS}
    assert "native/FurutaPendulum.fmu" in names  # the default plant is among them


def test_the_core_requires_no_toolchain_exporter_cluster_or_plotting(made):
    """Requires-Dist without an extra marker: what `pip install <wheel>` pulls."""
    lines = re.findall(r"^Requires-Dist: (.+)$", _metadata(made[0]), re.M)
    core = {_requirement_name(r) for r in lines if "extra ==" not in r}
    assert core == CORE
    assert not core & HEAVY
    extras = {m.group(1) for m in (re.search(r'extra == "([^"]+)"', r) for r in lines) if m}
    assert {"studies", "build", "docs", "test"} <= extras


def test_the_version_is_pyprojects_and_furuta_cosim_prints_it(made, installed):
    pyproject = (ROOT / "pyproject.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', pyproject, re.M).group(1)
    assert dist.wheel_version(made[0]) == version
    assert re.search(rf"^Version: {re.escape(version)}$", _metadata(made[0]), re.M)
    venv, _ = installed
    p = subprocess.run(
        [str(venv / "bin" / "furuta-cosim"), "--version"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 0 and p.stdout.split()[-1] == version, p


@pytest.mark.slow
def test_the_installed_command_runs_the_packaged_fmu_from_another_folder(installed, tmp_path):
    """The installed furuta-cosim runs its own (native) FMU, outside the project, and writes
    the bytes that the clone writes with the pythonfmu edition."""
    venv, purelib = installed
    where = subprocess.run(
        [
            str(venv / "bin" / "python"),
            "-c",
            "import cosim, cosim.plant; print(cosim.__file__); print(cosim.plant.plant_fmu())",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout.split()
    assert Path(where[0]).is_relative_to(purelib), where  # not the clone's editable install
    assert Path(where[1]) == purelib / "cosim" / "data" / "native" / "FurutaPendulum.fmu"
    args = ("run", "--controller", "smc-ann", "--preset", "demo", "--out")
    p = subprocess.run(
        [str(venv / "bin" / "furuta-cosim"), *args, "x.csv"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    clone = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            *args,
            str(tmp_path / "clone.csv"),
            "--fmu",
            str(BUILD / "FurutaPendulum.fmu"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert clone.returncode == 0, clone.stderr
    assert (tmp_path / "x.csv").read_bytes() == (tmp_path / "clone.csv").read_bytes()


@pytest.mark.slow
def test_the_installed_compare_writes_the_figure_with_the_studies_extra(installed, tmp_path):
    venv, _ = installed
    p = subprocess.run(
        [str(venv / "bin" / "furuta-cosim"), "compare", "--preset", "demo", "--out-dir", "res"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "res" / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_installed_command_names_a_missing_extra_in_one_line(installed, tmp_path):
    """matplotlib made unimportable (None in sys.modules): compare says [studies], and
    writes nothing."""
    venv, _ = installed
    code = (
        "import sys; sys.modules['matplotlib'] = None; from cosim.cli import main; "
        "sys.exit(main(['compare', '--preset', 'demo', '--out-dir', 'res']))"
    )
    p = subprocess.run(
        [str(venv / "bin" / "python"), "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 1
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    assert "[studies]" in p.stderr and "pip install" in p.stderr, p.stderr
    assert not (tmp_path / "res").exists()


# -- the FMU release ------------------------------------------------------------------


def test_the_release_holds_every_fmu_under_a_distinct_name_and_the_systems(made):
    release = made[2]
    with zipfile.ZipFile(release) as z:
        names = set(z.namelist())
        fmus = {dist.release_name(e): e for e in EDITIONS}
        assert len(fmus) == len(EDITIONS)
        for name, e in fmus.items():
            assert z.read(name) == e.target(BUILD).read_bytes(), name
        expected = {
            "FurutaPendulum-native-fmi2.fmu",
            "FurutaPendulum-native-fmi3.fmu",
            "FurutaPendulum-python-fmi2.fmu",
            "FurutaPendulum-python-fmi3.fmu",
            "SmcAnnController-python-fmi2.fmu",
            "SmcAnnController-native-fmi2.fmu",
            "SmcAnnController-native-fmi3.fmu",
        }
        assert expected <= set(fmus)
        # the systems of the pythonfmu FMUs, and of the native ones under native/
        systems = {
            f"{folder}FurutaClosedLoop{suffix}"
            for folder in ("", "native/")
            for suffix in (
                ".ssp",
                "/OspSystemStructure.xml",
                "/FurutaPendulum.fmu",
                "/SmcAnnController.fmu",
            )
        }
        for folder in ("", "native/"):
            assert (
                z.read(f"{folder}FurutaClosedLoop.ssp")
                == (BUILD / folder / "FurutaClosedLoop.ssp").read_bytes()
            ), folder
        assert names == set(fmus) | systems | {"README.md", "SHA256SUMS"}
        readme = z.read("README.md").decode()
    for name in fmus:
        assert f"`{name}`" in readme, name
    assert re.search(r"^\| `FurutaPendulum-native-fmi2.fmu` .*darwin64 \(", readme, re.M)


def test_the_release_checksums_verify_with_sha256sum(made, tmp_path):
    with zipfile.ZipFile(made[2]) as z:
        z.extractall(tmp_path)
    sums = (tmp_path / "SHA256SUMS").read_text().splitlines()
    listed = {line.split("  ", 1)[1] for line in sums}
    on_disk = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()}
    assert listed == on_disk - {"SHA256SUMS"}
    for line in sums:
        digest, name = line.split("  ", 1)
        assert hashlib.sha256((tmp_path / name).read_bytes()).hexdigest() == digest
    # coreutils' sha256sum, a second reader of the file's format, as a user checks it
    p = subprocess.run(
        ["sha256sum", "-c", "SHA256SUMS"], cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 0, p.stdout + p.stderr
    (tmp_path / "README.md").write_text("changed\n")
    p = subprocess.run(
        ["sha256sum", "-c", "--quiet", "SHA256SUMS"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode != 0 and "README.md" in p.stdout


def test_the_release_and_the_wheel_are_the_same_bytes_when_made_again(made, tmp_path):
    assert dist.main(["--build", str(BUILD), "--dest", str(tmp_path)]) == 0
    for first in made:
        assert (tmp_path / first.name).read_bytes() == first.read_bytes(), first.name


def test_a_missing_build_is_named_and_nothing_is_written(tmp_path, capsys):
    build = tmp_path / "build"
    for relative in dist.built_files(BUILD):
        if relative.parts[0] != "fmi3":
            (build / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(BUILD / relative, build / relative)
    assert dist.main(["--build", str(build), "--dest", str(tmp_path / "dist")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fmi3/FurutaPendulum.fmu" in err and "make fmu" in err
    assert not (tmp_path / "dist").exists()


# -- the macOS binaries' architectures, read from their headers ----------------------------


def test_mach_o_architectures_of_thin_and_universal_headers():
    import struct

    thin_arm = b"\xcf\xfa\xed\xfe" + struct.pack("<i", 0x0100000C) + bytes(24)
    fat = (
        b"\xca\xfe\xba\xbe"
        + struct.pack(">I", 2)
        + struct.pack(">iiIII", 0x01000007, 3, 4096, 10, 12)
        + struct.pack(">iiIII", 0x0100000C, 0, 8192, 10, 14)
    )
    assert dist.macho_architectures(thin_arm) == ["arm64"]
    assert dist.macho_architectures(fat) == ["x86_64", "arm64"]
    assert dist.macho_architectures(b"\x7fELF" + bytes(20)) == ["not Mach-O"]
    with zipfile.ZipFile(BUILD / "native" / "fmi3" / "FurutaPendulum.fmu") as z:
        dylib = z.read("binaries/aarch64-darwin/FurutaPendulum.dylib")
    assert dist.macho_architectures(dylib) == ["arm64"]
