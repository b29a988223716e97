"""cosim.distribution (the version, the extras) and cosim.data (where the built files are found).

A missing extra is simulated by ``None`` in ``sys.modules``, which makes its import fail
with ModuleNotFoundError as an absent package does.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from cosim import data, distribution

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = (ROOT / "pyproject.toml").read_text()


def test_the_version_is_the_one_of_pyproject():
    assert distribution.version() == re.search(r'^version = "([^"]+)"', PYPROJECT, re.M).group(1)


def test_python_m_cosim_prints_the_version():
    p = subprocess.run(
        [sys.executable, "-m", "cosim", "--version"], capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 0 and p.stdout == f"furuta-smc-ann {distribution.version()}\n"


@pytest.mark.parametrize(
    "module,extra",
    [
        ("matplotlib.pyplot", "studies"),
        ("PIL", "studies"),
        ("distributed", "studies"),
        ("dask", "studies"),
        ("scipy.linalg", "studies"),
        ("tqdm", "studies"),
        ("imageio_ffmpeg", "studies"),
        ("pythonfmu", "build"),
        ("pythonfmu3", "build"),
        ("ziglang", "build"),
        ("markdown", "build"),
        ("mkdocs", "docs"),
        ("sympy", "test"),
        ("fmpy", None),
        ("numpy", None),
        ("no_such_module", None),
    ],
)
def test_each_module_is_mapped_to_the_extra_that_pyproject_gives_it(module, extra):
    assert distribution.extra_of(module) == extra


def _cli(prelude: str, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    code = f"import sys; {prelude}; from cosim.cli import main; sys.exit(main({argv!r}))"
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    "blocked,argv,extra",
    [
        ("scipy", ["run", "--controller", "lqr", "--t-end", "0.1", "--out", "x.csv"], "studies"),
        ("pythonfmu", ["run", "--backend", "python", "--t-end", "0.1", "--out", "x.csv"], "build"),
        ("matplotlib", ["compare", "--t-end", "0.1", "--out-dir", "out"], "studies"),
        ("distributed", ["sweep", "--grid", "theta2_0=0.1", "--out", "x.csv"], "studies"),
        ("matplotlib", ["report", "--out-dir", "out"], "studies"),
        ("scipy", ["identify", "--data", "rec.csv", "--out", "x.json"], "studies"),
    ],
)
def test_a_command_without_its_extra_says_which_in_one_line_and_writes_nothing(
    blocked, argv, extra, tmp_path, plant_fmu
):
    p = _cli(f"sys.modules[{blocked!r}] = None", argv, tmp_path)
    assert p.returncode == 1, p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    assert f"[{extra}] extra" in p.stderr and blocked in p.stderr
    assert f"pip install 'furuta-smc-ann[{extra}]'" in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_compare_without_the_studies_extra_writes_its_csvs_with_no_figure(tmp_path, plant_fmu):
    # The core (fmpy, numpy, pandas, orjson) runs compare's runs and CSVs; only the figure
    # needs matplotlib.
    p = _cli(
        "sys.modules['matplotlib'] = None",
        ["compare", "--t-end", "0.1", "--out-dir", "out", "--no-figure"],
        tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in (tmp_path / "out").iterdir()) == [
        "smc-ann.csv",
        "smc-sat.csv",
        "smc-sgn.csv",
    ]
    assert "compare.png" not in p.stdout


def test_a_missing_module_of_no_extra_is_not_disguised():
    @distribution.one_line_for_missing_extras
    def main():
        import no_such_module_of_any_extra  # noqa: F401

    with pytest.raises(ModuleNotFoundError):
        main()


def test_build_and_dist_name_a_missing_build_extra_in_one_line(tmp_path):
    code = (
        "import sys; sys.modules['pythonfmu'] = None; "
        "from fmu_src.packaging.build import main; "
        f"sys.exit(main(['--dest', {str(tmp_path / 'b')!r}, '--only', 'FurutaPendulum.fmu']))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 1 and p.stderr.count("\n") == 1, p.stderr
    assert "[build] extra" in p.stderr
    assert not list((tmp_path / "b").glob("*.fmu"))


# -- cosim.data --------------------------------------------------------------------


def test_a_clone_looks_in_its_build_folder_first_then_in_the_package():
    assert (ROOT / "pyproject.toml").is_file()  # this is a clone
    assert data.ROOTS == (ROOT / "build", ROOT / "cosim" / "data")


def test_find_takes_the_first_root_that_has_the_file(tmp_path, monkeypatch):
    first, second = tmp_path / "a", tmp_path / "b"
    for root in (first, second):
        (root / "native").mkdir(parents=True)
    (second / "native" / "X.fmu").write_bytes(b"second")
    monkeypatch.setattr(data, "ROOTS", (first, second))
    assert data.find("native/X.fmu") == second / "native" / "X.fmu"
    (first / "native" / "X.fmu").write_bytes(b"first")
    assert data.find(Path("native", "X.fmu")) == first / "native" / "X.fmu"
    assert data.find("native/Y.fmu") is None


def test_the_clones_default_plant_is_the_native_build(plant_fmu):
    from cosim.plant import DEFAULT_PLANT
    from cosim.plant import plant_fmu as default
    from fmu_src.packaging.build import EDITIONS

    native2 = [
        e for e in EDITIONS if e.native and e.fmi_version == 2 and e.model == "FurutaPendulum"
    ]
    assert [Path(e.name) for e in native2] == [DEFAULT_PLANT]
    assert default() == ROOT / "build" / DEFAULT_PLANT
