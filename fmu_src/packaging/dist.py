"""The release files: ``python -m fmu_src.packaging.dist [--build build] [--dest dist]``.

``make dist`` runs it after ``make fmu``.  It writes into ``dest``:

1. the wheel and the sdist of the project, built by setuptools' PEP 517 hooks
   (no isolation, no network) from a staged copy of the source tree whose
   :mod:`cosim.data` holds the built files (:func:`built_files`) in the build
   folder's layout, so that the installed master finds them there
   (:mod:`cosim.data`);
2. ``furuta-fmus-<version>.zip`` (:func:`write_release`), as the Modelica
   Reference-FMUs publish theirs: every FMU under a distinct name
   (:func:`release_name`: model, edition, FMI version), the SSP and OSP systems,
   a ``README.md`` (which FMU for which tool and OS, what each needs: written
   from the FMUs' own binaries) and ``SHA256SUMS`` (``sha256sum -c SHA256SUMS``
   verifies it).  The version is the wheel's.

Both lists come from what the build writes: the editions of
:data:`fmu_src.packaging.build.EDITIONS` and the system files of
:mod:`cosim.system`; a new edition enters the wheel and the zip with no change
here.  Every time stamp is fixed (the sources' date, ``SOURCE_DATE_EPOCH``, for
the wheel and the sdist; 1980-01-01 in the zip), so that the same build gives the same
bytes.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import io
import os
import re
import shutil
import struct
import subprocess
import sys
import tarfile
import tempfile
import zipfile
from pathlib import Path

from cosim.distribution import one_line_for_missing_extras

from .archive import MODEL_DESCRIPTION, write_fmu
from .build import EDITIONS, ROOT, Edition
from .generation_date import source_epoch

#: What the staged source tree holds besides the packages' folders.
TOP_FILES = ("pyproject.toml", "README.md", "LICENSE")
PACKAGE_FOLDERS = ("cosim", "controllers", "fmu_src")
#: Where the built files go in the staged tree (the package :mod:`cosim.data`).
DATA_PACKAGE = Path("cosim", "data")
_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", ".build-*", "*.tmp")


class DistError(RuntimeError):
    """The release cannot be made (the message says why)."""


#: The folders of ``build`` with a closed-loop system: the pythonfmu FMUs' and the native
#: ones' (``python -m cosim.system``).
SYSTEM_FOLDERS = ("", "native")


def system_name() -> str:
    from cosim.system import SYSTEM_NAME

    return SYSTEM_NAME


def built_files(build: Path) -> list[Path]:
    """The files of ``build`` that a release carries, relative to it, in order: the
    editions, then per system folder (:data:`SYSTEM_FOLDERS`) the SSP system and the OSP
    system's folder.

    Raises
    ------
    DistError
        If one is missing (``make fmu`` builds them).
    """
    build = Path(build)
    name = system_name()
    files = [Path(e.name) for e in EDITIONS]
    missing = []
    for folder in SYSTEM_FOLDERS:
        files.append(Path(folder, f"{name}.ssp"))
        osp = build / folder / name
        files += sorted(p.relative_to(build) for p in osp.glob("*") if p.is_file())
        if not (osp / "OspSystemStructure.xml").is_file():
            missing.append(str(osp / "OspSystemStructure.xml"))
    missing = [str(build / f) for f in files if not (build / f).is_file()] + missing
    if missing:
        raise DistError(f"not built: {', '.join(missing)} (run 'make fmu')")
    return files


def release_name(edition: Edition) -> str:
    """``FurutaPendulum-native-fmi2.fmu``: the model, the edition, the FMI version."""
    kind = "native" if edition.native else "python"
    return f"{edition.model}-{kind}-fmi{edition.fmi_version}.fmu"


# -- the wheel and the sdist ---------------------------------------------------------


def stage_project(root: Path, build: Path, folder: Path) -> Path:
    """Copy the project's sources of ``root`` and the built files of ``build`` into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in TOP_FILES:
        shutil.copy2(root / name, folder / name)
    for name in PACKAGE_FOLDERS:
        shutil.copytree(root / name, folder / name, ignore=_IGNORE)
    for relative in built_files(build):
        target = folder / DATA_PACKAGE / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(build / relative, target)
    return folder


def _pin_times(folder: Path, epoch: int) -> None:
    for path in [folder, *folder.rglob("*")]:
        os.utime(path, (epoch, epoch), follow_symlinks=False)


#: setuptools' PEP 517 hooks in the staged tree (its log goes to stdout: the names to a
#: file; the hooks rewrite sys.argv, so it is read first).
_HOOKS = (
    "import pathlib, sys\nfrom setuptools import build_meta as b\n"
    "out, names = sys.argv[1:3]\n"
    "made = [b.build_wheel(out), b.build_sdist(out)]\n"
    "pathlib.Path(names).write_text('\\n'.join(made))\n"
)


def build_distributions(root: Path, build: Path, dest: Path) -> list[Path]:
    """The wheel and the sdist of ``root`` carrying ``build``'s files, written into ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    epoch = source_epoch(root) or 315532800  # 1980-01-01, the earliest a zip can hold
    env = {**os.environ, "SOURCE_DATE_EPOCH": str(epoch)}
    with tempfile.TemporaryDirectory(prefix="furuta-dist-") as tmp:
        stage = stage_project(root, build, Path(tmp) / "src")
        _pin_times(stage, epoch)
        out = Path(tmp) / "out"
        names = Path(tmp) / "names.txt"
        p = subprocess.run(
            [sys.executable, "-c", _HOOKS, str(out), str(names)],
            cwd=stage,
            env=env,
            capture_output=True,
            text=True,
        )
        if p.returncode != 0:
            tail = (p.stderr.strip().splitlines() or ["no message"])[-1]
            raise DistError(f"setuptools could not build the wheel: {tail}")
        made = []
        for name in names.read_text().split():
            if name.endswith(".tar.gz"):
                pin_sdist_times(out / name, epoch)
            shutil.copyfile(out / name, dest / name)
            made.append(dest / name)
    return made


def pin_sdist_times(path: Path, epoch: int) -> None:
    """Rewrite the sdist ``path`` with every time stamp ``epoch``: setuptools dates the files
    it writes (PKG-INFO, setup.cfg, the folders) and gzip its header with the time of
    the build."""
    with tarfile.open(path) as src:
        members = [(m, src.extractfile(m).read() if m.isfile() else None) for m in src.getmembers()]
    buf = io.BytesIO()
    with (
        gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=epoch) as gz,
        tarfile.open(fileobj=gz, mode="w", format=tarfile.PAX_FORMAT) as dst,
    ):
        for member, data in members:
            member.mtime = epoch
            member.pax_headers = {
                k: v for k, v in member.pax_headers.items() if k not in ("mtime", "atime", "ctime")
            }
            dst.addfile(member, None if data is None else io.BytesIO(data))
    Path(path).write_bytes(buf.getvalue())


def wheel_version(wheel: Path) -> str:
    """The version in a wheel's file name (``name-1.2.3-py3-none-any.whl``)."""
    return Path(wheel).name.split("-")[1]


# -- the FMU release -----------------------------------------------------------------

_MACHO_CPU = {0x01000007: "x86_64", 0x0100000C: "arm64"}


def macho_architectures(data: bytes) -> list[str]:
    """The architectures of a Mach-O file: one (thin, 64-bit) or a universal binary's slices."""
    if data[:4] == b"\xca\xfe\xba\xbe":  # fat header, big-endian
        count = struct.unpack_from(">I", data, 4)[0]
        cpus = [struct.unpack_from(">i", data, 8 + 20 * i)[0] for i in range(count)]
    elif data[:4] == b"\xcf\xfa\xed\xfe":  # thin 64-bit, little-endian
        cpus = [struct.unpack_from("<i", data, 4)[0]]
    else:
        return ["not Mach-O"]
    return [_MACHO_CPU.get(c & 0xFFFFFFFF, hex(c & 0xFFFFFFFF)) for c in cpus]


def platforms(fmu: Path) -> list[str]:
    """The platform folders of ``fmu``'s ``binaries/`` (a macOS one with its architectures)."""
    out = {}
    with zipfile.ZipFile(fmu) as z:
        for name in sorted(z.namelist()):
            parts = name.split("/")
            if parts[0] != "binaries" or len(parts) < 3 or not parts[2]:
                continue
            label = parts[1]
            if name.endswith(".dylib"):
                label += f" ({' + '.join(macho_architectures(z.read(name)))})"
            out.setdefault(parts[1], label)
    return list(out.values())


def interfaces(fmu: Path) -> list[str]:
    with zipfile.ZipFile(fmu) as z:
        xml = z.read(MODEL_DESCRIPTION).decode()
    return [
        short
        for tag, short in (("CoSimulation", "CS"), ("ModelExchange", "ME"))
        if re.search(rf"<{tag}\b", xml)
    ]


#: What an edition needs on the machine that runs it.
NEEDS = {True: "nothing (C, no Python)", False: "CPython 3.10+, shared library"}

_README = """\
# Furuta pendulum FMUs {version}

The FMUs of furuta-smc-ann {version}: the damped Furuta pendulum (`FurutaPendulum`) and
its sliding mode controller with an RBF-network compensator (`SmcAnnController`), with
the closed loop as an SSP and an OSP system.  Each FMU carries its documentation
(`documentation/`) and its variables with units and start values.

| File | FMI | Interfaces | Binaries | Needs |
|---|---|---|---|---|
{rows}

## Which one

- **Any FMI tool on Linux, Windows or macOS**: a `native` FMU, `-fmi2` or `-fmi3` as
  the tool imports.  The native editions are C generated from the model and need
  nothing else; on Linux x86_64 their results are bit-identical to the `python`
  editions'.
- **The `python` editions** run the model's Python code inside the FMU (pythonfmu,
  pythonfmu3): take them to read or change the model in Python.  They need a CPython
  3.10 or newer with its shared library on the machine (Linux: `libpython3.X.so.1.0`,
  found by the FMU's loader, or named by `$FURUTA_FMU_LIBPYTHON`).
- **`SmcAnnController-*.fmu`**: the paper's controller (SMC, SMC+ANN), to close the
  loop in a tool; its `native` editions give the `python` one's outputs bit for bit.
- **`native/{system}.ssp`**: the closed loop of the two native FMI 2.0 FMUs (their
  connections and the demo's parameter set) for SSP 1.0 tools; **`native/{system}/`**: the
  same for libcosim (`OspSystemStructure.xml` with its two FMUs beside it).  They need no
  Python.  **`{system}.ssp`** and **`{system}/`**: the same of the `python` FMI 2.0 FMUs.

## Where they have been run

- Linux x86_64: every FMU (fmpy; the systems with libcosim, ecos and the project's
  master; the native system with no libpython on the machine).
- Linux aarch64 (under qemu): the native editions, bit-identical to x86_64, the closed
  loop included.
- Windows x86_64 (under wine): the native editions, within 4.4e-16 of Linux (the closed
  loop within 1e-14 of each signal's range).
- macOS: built, never run.  The `python` editions' Windows binaries: built, never run.

Verify the files: `sha256sum -c SHA256SUMS`.
"""


def readme(version: str, rows: list[tuple[str, Edition, Path]]) -> str:
    lines = []
    for name, edition, fmu in rows:
        lines.append(
            f"| `{name}` | {edition.fmi_version}.0 | {', '.join(interfaces(fmu))} "
            f"| {', '.join(platforms(fmu))} | {NEEDS[edition.native]} |"
        )
    return _README.format(version=version, rows="\n".join(lines), system=system_name())


def release_members(build: Path, version: str) -> dict[str, bytes]:
    """The zip's members: the FMUs renamed, the systems, README.md and SHA256SUMS."""
    build = Path(build)
    files = built_files(build)
    editions = {Path(e.name): e for e in EDITIONS}
    members, rows = {}, []
    for relative in files:
        edition = editions.get(relative)
        if edition is not None:
            name = release_name(edition)
            rows.append((name, edition, build / relative))
        else:
            name = relative.as_posix()
        if name in members:
            raise DistError(f"two files would be {name} in the release")
        members[name] = (build / relative).read_bytes()
    members["README.md"] = readme(version, rows).encode()
    members["SHA256SUMS"] = "".join(
        f"{hashlib.sha256(members[n]).hexdigest()}  {n}\n" for n in sorted(members)
    ).encode()
    return members


def write_release(build: Path, dest: Path, version: str) -> Path:
    """Write ``dest/furuta-fmus-<version>.zip`` (module docstring); return its path."""
    return write_fmu(release_members(build, version), Path(dest) / f"furuta-fmus-{version}.zip")


@one_line_for_missing_extras
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m fmu_src.packaging.dist", description=__doc__.splitlines()[0].strip("`")
    )
    parser.add_argument(
        "--build",
        type=Path,
        default=ROOT / "build",
        help="the build folder of make fmu (default: the project's build/)",
    )
    parser.add_argument(
        "--dest",
        type=Path,
        default=ROOT / "dist",
        help="output folder (default: the project's dist/)",
    )
    args = parser.parse_args(argv)
    try:
        built_files(args.build)
        made = build_distributions(ROOT, args.build, args.dest)
        made.append(write_release(args.build, args.dest, wheel_version(made[0])))
    except DistError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for path in made:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
