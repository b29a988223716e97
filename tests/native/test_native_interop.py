"""The native editions (C, no Python) in the FMI ecosystem: checkers, sources, binaries, importers.

``build/native/FurutaPendulum.fmu`` (FMI 2.0) and ``build/native/fmi3/FurutaPendulum.fmu``
(FMI 3.0), both Co-Simulation and Model Exchange, binaries for every platform of
``fmu_src.packaging.native.toolchain`` and their C sources.

Oracles:

- two independent offline checkers: fmpy's ``validate_fmu`` and
  fmu-manipulation-toolbox's ``fmutool -check``;
- the FMU's own sources built by another compiler and build system (fmpy's
  ``build_platform_binary``: CMake and the host's cc, instead of the
  project's zig): the rebuilt source-code FMU must give the shipped binary's
  results bit for bit;
- the FMI headers that fmpy ships (``fmi2Functions.h``, ``fmi3Functions.h``):
  the names every binary must export, read from their ``#define``s, not typed
  here; the binaries read by the file formats' own layouts (ELF, PE, Mach-O,
  parsed below with the standard library only) and, for ELF, binutils'
  ``nm -D`` and ``objdump -T`` as a second reader;
- two other importers against fmpy: libcosim (the Open Simulation Platform's
  C++ engine, through libcosimpy; FMI 2.0 only) and ecos (a C++ engine, its
  command line in a clean environment, as tests/cosim/test_ecos.py runs it);
- the FMI cross-check's rules and fmpy's cross-check code, through the
  project's bundle writer and checker (``python -m fmu_src.packaging.crosscheck``,
  the commands of the Makefile's ``crosscheck`` target).
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

# The tolerances of the importers, justified where they are measured (one definition each).
from test_ecos import ECOS_CSV_ATOL, SCENARIO
from test_interop import LIBCOSIM_ATOL, SAME_CODE_RTOL

ROOT = Path(__file__).resolve().parents[2]
NATIVE = {
    "fmi2": ROOT / "build" / "native" / "FurutaPendulum.fmu",
    "fmi3": ROOT / "build" / "native" / "fmi3" / "FurutaPendulum.fmu",
}
FMI_VERSION = {"fmi2": "2.0", "fmi3": "3.0"}
MODEL = "FurutaPendulum"
STATES = ("theta1", "theta2", "omega1", "omega2")
DERIVATIVES = tuple(f"der({name})" for name in STATES)
PHYSICAL = ("m2", "l1", "l2", "I1", "I2", "c1", "c2", "g")
STEP = 0.01
SEED = 27182818
# A compiler, CMake and a simulation of two FMUs: well under a minute; the bound only
# stops a hung child.
TIMEOUT = 600

# The platforms of fmu_src.packaging.native.toolchain: binaries/<folder> -> (format, CPU).
PLATFORMS = {
    "fmi2": {
        "linux64": ("ELF", "x86_64"),
        "win64": ("PE", "x86_64"),
        "darwin64": ("Mach-O universal", ("x86_64", "aarch64")),
    },
    "fmi3": {
        "x86_64-linux": ("ELF", "x86_64"),
        "aarch64-linux": ("ELF", "aarch64"),
        "x86_64-windows": ("PE", "x86_64"),
        "x86_64-darwin": ("Mach-O", "x86_64"),
        "aarch64-darwin": ("Mach-O", "aarch64"),
    },
}
SUFFIX = {"ELF": ".so", "PE": ".dll", "Mach-O": ".dylib", "Mach-O universal": ".dylib"}
# What a platform's linker may export besides the FMI functions (names without
# Mach-O's underscore): GNU ld's section bounds in an ELF shared object (lld, zig's
# linker, adds none); the symbols a Mach-O linker synthesizes, the image's own
# header ``__mh_dylib_header`` and ``___dso_handle`` (zig's lld exports both, found
# in the symbol table and the export trie alike; Apple's ld marks them private); a
# PE DLL's export directory lists only what the code exports.
PLATFORM_EXPORTS = {
    "ELF": {"_init", "_fini", "_edata", "_end", "__bss_start"},
    "PE": set(),
    "Mach-O": {"_mh_dylib_header", "__dso_handle"},
}
PLATFORM_EXPORTS["Mach-O universal"] = PLATFORM_EXPORTS["Mach-O"]
# The oldest glibc the Linux binaries are built for (toolchain: x86_64-linux-gnu.2.17):
# CentOS 7 and manylinux2014.
MAX_GLIBC = (2, 17)
# The libraries a Linux binary may need: glibc's own, never a libpython.
GLIBC_LIBRARIES = re.compile(r"(libc|libm|libdl|libpthread|librt)\.so\.\d+|ld-linux.*\.so\.\d+")


@pytest.fixture(params=sorted(NATIVE), scope="module")
def edition(request) -> str:
    """``"fmi2"`` or ``"fmi3"``, the native FMU built, or skip (fails under CI=true)."""
    if not NATIVE[request.param].is_file():
        pytest.skip(f"{NATIVE[request.param]} not built: run 'make fmu'")
    return request.param


def _need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    return path


# -- 1. offline checkers -------------------------------------------------------------


def test_fmpy_validate_reports_nothing(edition):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(NATIVE[edition])) == []


def test_fmutool_check_reports_nothing(edition, tmp_path):
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    p = subprocess.run(
        [fmutool, "-input", str(NATIVE[edition]), "-check"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    text = p.stdout + p.stderr
    assert p.returncode == 0, text
    assert f"compliant with FMI-{FMI_VERSION[edition]}" in text
    assert "No semantic error" in text
    problems = [
        line
        for line in text.splitlines()
        if line.split("|")[0].strip() in ("WARNING", "ERROR", "CRITICAL")
    ]
    assert problems == [], text


# -- 2. the source-code FMU -------------------------------------------------------------


def _random_experiment(md, n: int):
    """Start values (parameters within 20 % of the FMU's defaults, a random state) and a
    torque signal of n steps, all from SEED."""
    rng = np.random.default_rng(SEED)
    starts = {v.name: float(v.start) for v in md.modelVariables if v.name in PHYSICAL}
    assert sorted(starts) == sorted(PHYSICAL)
    start = {name: value * rng.uniform(0.8, 1.2) for name, value in starts.items()}
    start.update(
        theta1_0=rng.uniform(-1, 1),
        theta2_0=rng.uniform(-0.5, 0.5),
        omega1_0=rng.uniform(-1, 1),
        omega2_0=rng.uniform(-1, 1),
    )
    signal = np.array(
        list(zip(np.arange(n + 1) * STEP, rng.uniform(-0.05, 0.05, n + 1))),
        dtype=[("time", np.float64), ("tau", np.float64)],
    )
    return start, signal


def _simulate(fmu, fmi_type: str, start: dict, signal, n: int):
    from fmpy import simulate_fmu

    return simulate_fmu(
        str(fmu),
        fmi_type=fmi_type,
        start_time=0.0,
        stop_time=n * STEP,
        output_interval=STEP,
        relative_tolerance=1e-8,
        start_values=start,
        input=signal,
        output=[*STATES, *DERIVATIVES],
    )


@pytest.fixture(scope="module")
def source_build(edition, tmp_path_factory):
    """(rebuilt folder, its host binary, the binary's platform folder): the FMU
    unzipped, its binaries/ emptied, rebuilt from sources/ by fmpy (CMake + the
    host's C compiler), every file under tmp_path."""
    import fmpy
    from fmpy.build import build_platform_binary

    if shutil.which("cmake", path=str(Path(sys.executable).parent)) is None:
        pytest.skip("the cmake package (test extra) is not installed in the venv")
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc/gcc) for CMake")
    tmp = tmp_path_factory.mktemp(f"source-{edition}")
    fmu = tmp / f"{MODEL}.fmu"
    shutil.copyfile(NATIVE[edition], fmu)
    unzipdir = (tmp / "unzipped").resolve()
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzipdir)
    for child in (unzipdir / "binaries").iterdir():
        shutil.rmtree(child)
    assert list((unzipdir / "binaries").iterdir()) == []
    (tmp / "cmake").mkdir()
    with pytest.MonkeyPatch.context() as mp:  # fmpy runs "cmake" from PATH: the venv's
        mp.setenv(
            "PATH", os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
        )
        build_platform_binary(str(unzipdir), build_dir=str(tmp / "cmake"))
    folder = fmpy.platform if edition == "fmi2" else fmpy.platform_tuple
    binary = unzipdir / "binaries" / folder / f"{MODEL}{fmpy.sharedLibraryExtension}"
    return unzipdir, binary, folder


@pytest.mark.slow
@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_source_code_fmu_rebuilt_by_fmpy_gives_the_same_bits(edition, source_build, fmi_type):
    """The sources that the FMU declares build, by CMake and the host's compiler, into a
    binary that gives the shipped binary's results bit for bit, in both interfaces
    (Model Exchange: fmpy's CVode, itself deterministic).  The C keeps the Python's
    order of operations and switches floating-point contraction off itself, so
    another compiler and -O3 may not change a bit."""
    from fmpy import read_model_description

    unzipdir, binary, folder = source_build
    assert binary.is_file()
    with zipfile.ZipFile(NATIVE[edition]) as z:
        shipped = z.read(f"binaries/{folder}/{binary.name}")
    assert binary.read_bytes() != shipped, "the rebuilt binary is not a new one"
    n = 300
    md = read_model_description(str(NATIVE[edition]))
    start, signal = _random_experiment(md, n)
    rebuilt = _simulate(unzipdir, fmi_type, start, signal, n)
    original = _simulate(NATIVE[edition], fmi_type, start, signal, n)
    assert len(original) == n + 1
    assert original["theta2"][0] == start["theta2_0"]
    assert np.ptp(original["theta1"]) > 0.01  # it moved
    for name in ("time", *STATES, *DERIVATIVES):
        assert_array_equal(rebuilt[name], original[name], err_msg=name)


# -- 3. and 4. the binaries ------------------------------------------------------------------


def fmi_function_names(version: int) -> set[str]:
    """The FMI functions of ``version``: each ``#define fmiNXxx fmiNFullName(fmiNXxx)``
    of the standard's header that fmpy ships."""
    import fmpy

    header = Path(fmpy.__file__).parent / "c-code" / f"fmi{version}Functions.h"
    pattern = re.compile(
        rf"^\s*#define\s+(fmi{version}\w+)\s+fmi{version}FullName\(\1\)", re.MULTILINE
    )
    names = set(pattern.findall(header.read_text()))
    assert names, header
    return names


def _cstring(data: bytes, offset: int) -> str:
    return data[offset : data.index(b"\0", offset)].decode("ascii")


class Elf:
    """The parts of a little-endian 64-bit ELF shared object read here."""

    MACHINES = {62: "x86_64", 183: "aarch64"}  # EM_X86_64, EM_AARCH64

    def __init__(self, data: bytes):
        assert data[:4] == b"\x7fELF", "not ELF"
        assert data[4] == 2 and data[5] == 1, "not ELFCLASS64 little-endian"
        e_type, e_machine = struct.unpack_from("<HH", data, 16)
        assert e_type == 3, f"e_type {e_type} is not ET_DYN"
        self.cpu = self.MACHINES.get(e_machine, f"e_machine {e_machine}")
        (shoff,) = struct.unpack_from("<Q", data, 40)
        shentsize, shnum = struct.unpack_from("<HH", data, 58)
        self.data = data
        self.sections = [
            struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)
        ]

    def _of_type(self, sh_type: int):
        return [s for s in self.sections if s[1] == sh_type]

    def _strings(self, index: int) -> bytes:
        s = self.sections[index]
        return self.data[s[4] : s[4] + s[5]]

    def exports(self) -> set[str]:
        """Defined global/weak symbols of default or protected visibility in .dynsym."""
        (dynsym,) = self._of_type(11)  # SHT_DYNSYM
        strings = self._strings(dynsym[6])
        names = set()
        for off in range(dynsym[4], dynsym[4] + dynsym[5], 24):
            st_name, st_info, st_other, st_shndx, _, _ = struct.unpack_from(
                "<IBBHQQ", self.data, off
            )
            if (
                st_shndx != 0
                and st_info >> 4 in (1, 2, 10)
                and st_other & 3 in (0, 3)
                and st_info & 0xF not in (3, 4)
            ):  # not STT_SECTION, STT_FILE
                names.add(_cstring(strings, st_name))
        return names

    def needed(self) -> list[str]:
        """DT_NEEDED of the .dynamic section."""
        (dynamic,) = self._of_type(6)  # SHT_DYNAMIC
        strings = self._strings(dynamic[6])
        out = []
        for off in range(dynamic[4], dynamic[4] + dynamic[5], 16):
            tag, value = struct.unpack_from("<qQ", self.data, off)
            if tag == 0:
                break
            if tag == 1:  # DT_NEEDED
                out.append(_cstring(strings, value))
        return out

    def version_needs(self) -> dict[str, set[str]]:
        """{library: versions} of .gnu.version_r (SHT_GNU_verneed)."""
        out: dict[str, set[str]] = {}
        for sec in self._of_type(0x6FFFFFFE):
            strings = self._strings(sec[6])
            off = sec[4]
            for _ in range(sec[7]):  # sh_info entries
                _, cnt, file, aux, nxt = struct.unpack_from("<HHIII", self.data, off)
                versions = out.setdefault(_cstring(strings, file), set())
                a = off + aux
                for _ in range(cnt):
                    _, _, _, name, anext = struct.unpack_from("<IHHII", self.data, a)
                    versions.add(_cstring(strings, name))
                    a += anext
                off += nxt
        return out


class Pe:
    """The parts of a PE32+ DLL read here."""

    MACHINES = {0x8664: "x86_64", 0xAA64: "aarch64"}

    def __init__(self, data: bytes):
        assert data[:2] == b"MZ", "not a DOS/PE image"
        (pe,) = struct.unpack_from("<I", data, 0x3C)
        assert data[pe : pe + 4] == b"PE\0\0", "no PE signature"
        machine, nsections, _, _, _, optsize, characteristics = struct.unpack_from(
            "<HHIIIHH", data, pe + 4
        )
        assert characteristics & 0x2000, "not IMAGE_FILE_DLL"
        self.cpu = self.MACHINES.get(machine, f"Machine {machine:#x}")
        opt = pe + 24
        (magic,) = struct.unpack_from("<H", data, opt)
        assert magic == 0x20B, "not PE32+"
        self.export_rva, self.export_size = struct.unpack_from("<II", data, opt + 112)
        table = opt + optsize
        self.sections = [
            struct.unpack_from("<8sIIII", data, table + 40 * i) for i in range(nsections)
        ]
        self.data = data

    def _offset(self, rva: int) -> int:
        for _, vsize, vaddr, rawsize, rawptr in self.sections:
            if vaddr <= rva < vaddr + max(vsize, rawsize):
                return rawptr + rva - vaddr
        raise AssertionError(f"RVA {rva:#x} in no section")

    def exports(self) -> set[str]:
        """The names of the export directory."""
        if not self.export_rva:
            return set()
        d = self._offset(self.export_rva)
        nnames, _, names_rva = struct.unpack_from("<III", self.data, d + 24)
        names = self._offset(names_rva)
        return {
            _cstring(self.data, self._offset(struct.unpack_from("<I", self.data, names + 4 * i)[0]))
            for i in range(nnames)
        }


def _uleb(data: bytes, pos: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[pos]
        pos += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, pos


class MachO:
    """The parts of a thin 64-bit little-endian Mach-O dylib read here."""

    CPUS = {0x01000007: "x86_64", 0x0100000C: "aarch64"}  # CPU_TYPE_X86_64, CPU_TYPE_ARM64

    def __init__(self, data: bytes):
        magic, cputype, _, filetype, ncmds, _, _, _ = struct.unpack_from("<IiiIIIII", data, 0)
        assert magic == 0xFEEDFACF, f"magic {magic:#x}: not a thin 64-bit Mach-O"
        assert filetype == 6, f"filetype {filetype} is not MH_DYLIB"
        self.cpu = self.CPUS.get(cputype, f"cputype {cputype:#x}")
        self.data, self.symtab, self.trie = data, None, None
        off = 32
        for _ in range(ncmds):
            cmd, size = struct.unpack_from("<II", data, off)
            if cmd == 0x2:  # LC_SYMTAB
                self.symtab = struct.unpack_from("<IIII", data, off + 8)
            elif cmd in (0x22, 0x80000022):  # LC_DYLD_INFO(_ONLY)
                trie = struct.unpack_from("<II", data, off + 40)
                self.trie = trie if trie[1] else self.trie
            elif cmd == 0x80000033:  # LC_DYLD_EXPORTS_TRIE
                self.trie = struct.unpack_from("<II", data, off + 8)
            off += size

    def symtab_exports(self) -> set[str]:
        """External symbols defined in a section (N_EXT, N_SECT, not N_PEXT or a stab)."""
        symoff, nsyms, stroff, _ = self.symtab
        names = set()
        for i in range(nsyms):
            n_strx, n_type, _, _, _ = struct.unpack_from("<IBBHQ", self.data, symoff + 16 * i)
            if n_type & 0xE0 == 0 and n_type & 0x01 and not n_type & 0x10 and n_type & 0x0E == 0x0E:
                names.add(_cstring(self.data, stroff + n_strx))
        return names

    def trie_exports(self) -> set[str]:
        """The terminal nodes of the dyld export trie."""
        start, size = self.trie
        data, names = self.data[start : start + size], set()

        def walk(node: int, prefix: str) -> None:
            terminal, pos = _uleb(data, node)
            if terminal:
                names.add(prefix)
            pos += terminal
            children = data[pos]
            pos += 1
            for _ in range(children):
                end = data.index(b"\0", pos)
                edge = data[pos:end].decode("ascii")
                child, pos = _uleb(data, end + 1)
                walk(child, prefix + edge)

        walk(0, "")
        return names

    def exports(self) -> set[str]:
        """The exported names without Mach-O's leading underscore; symtab and trie agree."""
        assert self.symtab is not None and self.trie is not None, "no LC_SYMTAB or export trie"
        from_symtab, from_trie = self.symtab_exports(), self.trie_exports()
        assert from_symtab == from_trie, from_symtab ^ from_trie
        assert all(name.startswith("_") for name in from_trie)
        return {name[1:] for name in from_trie}


class UniversalMachO:
    """A universal (fat) Mach-O, as ``<mach-o/fat.h>`` lays it out: a big-endian
    ``fat_header`` (FAT_MAGIC 0xcafebabe, the number of slices), one ``fat_arch`` per
    slice (CPU type, subtype, offset, size, alignment as a power of two), the thin slices."""

    def __init__(self, data: bytes):
        magic, count = struct.unpack_from(">II", data, 0)
        assert magic == 0xCAFEBABE, f"magic {magic:#x}: not a universal Mach-O"
        self.arches = [struct.unpack_from(">iiIII", data, 8 + 20 * i) for i in range(count)]
        self.slices = []
        end = 8 + 20 * count
        for cputype, cpusubtype, offset, size, align in sorted(self.arches, key=lambda a: a[2]):
            assert offset % (1 << align) == 0, f"slice at {offset} not 2**{align}-aligned"
            assert offset >= end and offset + size <= len(data), "slices overlap or overrun"
            end = offset + size
            thin = MachO(data[offset : offset + size])
            # The header's CPU type and subtype are the slice's own (as lipo writes them).
            assert struct.unpack_from("<ii", data, offset + 4) == (cputype, cpusubtype)
            self.slices.append(thin)
        self.cpu = tuple(sorted(thin.cpu for thin in self.slices))

    def exports(self) -> set[str]:
        """The exports of the slices, which must all export the same names."""
        each = [thin.exports() for thin in self.slices]
        assert all(names == each[0] for names in each), [sorted(n ^ each[0]) for n in each]
        return each[0]


READERS = {"ELF": Elf, "PE": Pe, "Mach-O": MachO, "Mach-O universal": UniversalMachO}


def _binaries(edition: str) -> dict[str, bytes]:
    """{binaries/<folder>: bytes} of the FMU's one binary per platform folder."""
    with zipfile.ZipFile(NATIVE[edition]) as z:
        files = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
        folders = {n.split("/")[1] for n in files}
        assert folders == set(PLATFORMS[edition]), folders
        out = {}
        for folder, (fmt, _) in PLATFORMS[edition].items():
            expected = f"binaries/{folder}/{MODEL}{SUFFIX[fmt]}"
            assert [n for n in files if n.split("/")[1] == folder] == [expected]
            out[folder] = z.read(expected)
        return out


def test_every_binary_exports_the_fmi_functions_and_nothing_else(edition):
    version = 2 if edition == "fmi2" else 3
    required = fmi_function_names(version)
    assert len(required) == {2: 44, 3: 75}[version]  # the FMI 2.0.x / 3.0.x APIs
    for folder, data in _binaries(edition).items():
        fmt, cpu = PLATFORMS[edition][folder]
        binary = READERS[fmt](data)
        assert binary.cpu == (tuple(sorted(cpu)) if isinstance(cpu, tuple) else cpu), (
            folder,
            binary.cpu,
        )
        exports = binary.exports()
        assert required <= exports, (folder, sorted(required - exports))
        assert exports - required <= PLATFORM_EXPORTS[fmt], (folder, sorted(exports - required))


@pytest.mark.parametrize("model", [MODEL, "SmcAnnController"])
def test_universal_darwin64_reads_as_two_slices_in_file_and_llvm_objdump(model, tmp_path):
    """Second readers of the FMI 2.0 ``darwin64`` dylib of the plant and of the
    controller: ``file`` (libmagic) names a universal binary of x86_64 and arm64, and
    ``llvm-objdump --macho`` reads the same two slices from the fat header and, per
    slice, every FMI 2.0 function in its export trie; the reader above agrees."""
    fmu = _need(NATIVE["fmi2"].with_name(f"{model}.fmu"))
    with zipfile.ZipFile(fmu) as z:
        data = z.read(f"binaries/darwin64/{model}.dylib")
    (path := tmp_path / f"{model}.dylib").write_bytes(data)
    fat = UniversalMachO(data)
    assert fat.cpu == ("aarch64", "x86_64")
    assert fmi_function_names(2) <= fat.exports()
    for tool in ("file", "llvm-objdump"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not found")
    described = subprocess.run(
        ["file", "-b", str(path)], capture_output=True, text=True, check=True, timeout=TIMEOUT
    ).stdout
    assert described.startswith("Mach-O universal binary with 2 architectures"), described
    assert "x86_64" in described and "arm64" in described, described
    headers = subprocess.run(
        ["llvm-objdump", "--macho", "--universal-headers", str(path)],
        capture_output=True,
        text=True,
        check=True,
        timeout=TIMEOUT,
    ).stdout
    assert re.findall(r"^\s*nfat_arch (\d+)", headers, re.MULTILINE) == ["2"], headers
    assert sorted(re.findall(r"^architecture (\w+)", headers, re.MULTILINE)) == [
        "arm64",
        "x86_64",
    ], headers
    required = {f"_{name}" for name in fmi_function_names(2)}
    for arch in ("x86_64", "arm64"):
        trie = subprocess.run(
            ["llvm-objdump", "--macho", "--exports-trie", f"--arch={arch}", str(path)],
            capture_output=True,
            text=True,
            check=True,
            timeout=TIMEOUT,
        ).stdout
        exported = set(re.findall(r"\b(_fmi2\w+)\b", trie))
        assert exported == required, (arch, sorted(exported ^ required))


def _linux_binaries(edition: str) -> dict[str, bytes]:
    return {
        folder: data
        for folder, data in _binaries(edition).items()
        if PLATFORMS[edition][folder][0] == "ELF"
    }


def _glibc(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in version[len("GLIBC_") :].split("."))


def test_linux_binaries_need_glibc_2_17_at_most_and_no_libpython(edition):
    for folder, data in _linux_binaries(edition).items():
        elf = Elf(data)
        needed = elf.needed()
        assert needed and all(GLIBC_LIBRARIES.fullmatch(lib) for lib in needed), (folder, needed)
        assert not [lib for lib in needed if "python" in lib], (folder, needed)
        needs = elf.version_needs()
        assert set(needs) <= set(needed), (folder, needs)
        versions = [_glibc(v) for vs in needs.values() for v in vs if v.startswith("GLIBC_")]
        assert versions, (folder, needs)
        assert max(versions) <= MAX_GLIBC, (folder, needs)
        # Every version needed is glibc's (no GLIBCXX, no GCC_ of libgcc_s).
        assert all(v.startswith("GLIBC_") for vs in needs.values() for v in vs), needs


def test_elf_reader_agrees_with_binutils(edition, tmp_path):
    """The ELF reader above against ``nm -D --defined-only`` and ``objdump -T -p``."""
    nm, objdump = shutil.which("nm"), shutil.which("objdump")
    if nm is None or objdump is None:
        pytest.skip("binutils (nm, objdump) are not installed")
    for folder, data in _linux_binaries(edition).items():
        path = tmp_path / f"{folder}.so"
        path.write_bytes(data)
        elf = Elf(data)
        lines = subprocess.run(
            [nm, "-D", "--defined-only", str(path)],
            check=True,
            capture_output=True,
            text=True,
            timeout=60,
        ).stdout.splitlines()
        # "<value> <type> <name>"; type A: an ABI version node, not a symbol.
        from_nm = {line.split()[-1] for line in lines if line.split()[1] != "A"}
        assert from_nm == elf.exports(), folder
        dump = subprocess.run(
            [objdump, "-p", "-T", str(path)], check=True, capture_output=True, text=True, timeout=60
        ).stdout
        assert re.findall(r"^\s+NEEDED\s+(\S+)$", dump, re.MULTILINE) == elf.needed(), folder
        glibc = set(re.findall(r"\(?(GLIBC_[0-9.]+)\)?", dump))
        assert glibc == {v for vs in elf.version_needs().values() for v in vs}, folder


# -- 5. other importers ------------------------------------------------------------------


def _torques(n: int) -> list[float]:
    rng = np.random.default_rng(SEED)
    return [float(v) for v in rng.uniform(-0.05, 0.05, n)]


@pytest.mark.slow
def test_libcosim_gives_the_states_of_fmpy():
    """libcosim runs FMI 2.0 Co-Simulation only: the FMI 2.0 native edition."""
    pytest.importorskip("libcosimpy")
    from furuta_model import PendulumParameters, PendulumState
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from cosim.plant import FmuPlant

    fmu = _need(NATIVE["fmi2"])
    n = 300
    torques = _torques(n)
    start = {"l2": 0.25, "c1": 0.005, "theta1_0": 0.1, "theta2_0": 0.3, "omega2_0": -0.2}
    params = PendulumParameters().with_values(l2=0.25, c1=0.005)
    x0 = PendulumState(0.1, 0.3, 0.0, -0.2)
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(round(STEP * 1e9))  # [ns]
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="plant"))
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    for name, value in start.items():
        execution.real_initial_value(index, vr[name], value)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    out_vr = [vr[name] for name in STATES]
    got = []
    for tau in torques:
        override.slave_real_values(index, [vr["tau"]], [tau])
        assert execution.step()
        got.append(observer.last_real_values(index, out_vr))
    expected = []
    with FmuPlant(fmu, log=lambda *msg: None) as plant:
        plant.initialize(params, x0)
        for k, tau in enumerate(torques):
            assert plant.do_step(k * STEP, STEP, tau)
            expected.append(plant.outputs())
    assert np.ptp(np.array(expected)[:, 0]) > 0.01  # it moved
    assert_allclose(np.array(got), np.array(expected), rtol=SAME_CODE_RTOL, atol=LIBCOSIM_ATOL)


def _wheel_file(distribution: str, name: str, parent: str | None = None) -> Path:
    """The installed file ``name`` of ``distribution``, from its RECORD, or skip."""
    try:
        files = metadata.files(distribution) or []
    except metadata.PackageNotFoundError:
        pytest.skip(f"{distribution} is not installed (a test extra: make test installs it)")
    for entry in files:
        if entry.name == name and (parent is None or entry.parent.name == parent):
            return Path(entry.locate()).resolve()
    pytest.skip(f"{distribution} has no file {name} on this platform")


@pytest.mark.slow
def test_ecos_runs_the_native_fmus_like_fmpy(edition, tmp_path):
    """``ecos simulate`` (ecos 0.7.2, whose fmi4c loads FMI 1.0, 2.0 and 3.0 FMUs) runs
    both native editions as Co-Simulation in a clean environment (``env -i``, only
    PATH=/usr/bin:/bin and tbb's lib/ for libtbb.so.12: no Python at all), with the
    torque scenario of tests/cosim/test_ecos.py; fmpy's states to ecos's 6 decimals.

    ecos prints 'Function "fmi3GetVersion" is not provided by this FMU.' for every
    FMI 3.0 FMU (the pythonfmu3 one too) before 'Loading FMI version 3...': its probe,
    not the FMU (the export test above finds fmi3GetVersion in every binary)."""
    from fmpy import simulate_fmu

    if not sys.platform.startswith("linux"):
        pytest.skip("ecos's wheel here is Linux's")
    ecos = _wheel_file("ecospy", "ecos", parent="Scripts")
    assert os.access(ecos, os.X_OK), f"{ecos} has no run bit (tools/ecos_run_bits.py)"
    tbb_lib = _wheel_file("tbb", "libtbb.so.12").parent
    fmu = NATIVE[edition]
    (tmp_path / "torque.xml").write_text(SCENARIO)
    p = subprocess.run(
        [
            str(ecos),
            "simulate",
            "--path",
            str(fmu),
            "--stopTime",
            "1",
            "--stepSize",
            str(STEP),
            "--scenarioConfig",
            "torque.xml",
            "--logLevel",
            "warn",
        ],
        cwd=tmp_path,
        env={"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": str(tbb_lib)},
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert p.returncode == 0, f"ecos exit status {p.returncode}\n{p.stdout}\n{p.stderr}"
    if edition == "fmi3":
        assert "Loading FMI version 3" in p.stdout + p.stderr
    got = pd.read_csv(tmp_path / f"{MODEL}.csv", skipinitialspace=True)
    got.columns = [c.split("[")[0] for c in got.columns]
    signal = np.array(
        [(0.0, 0.01), (0.5, 0.01), (0.5, -0.02), (1.0, -0.02)],
        dtype=[("time", np.float64), ("tau", np.float64)],
    )
    expected = simulate_fmu(
        str(fmu),
        fmi_type="CoSimulation",
        start_time=0.0,
        stop_time=1.0,
        output_interval=STEP,
        input=signal,
        output=list(STATES),
    )
    # ecos steps while t + h <= stopTime with t added up: 99 steps to 0.99 s (test_ecos).
    n = len(got)
    assert n == 100
    assert_allclose(got["time"], np.arange(n) * STEP, rtol=0, atol=1e-9)
    assert got["instance::theta2"].iloc[0] == 0.4  # the FMU's default start
    for name in STATES:
        assert_allclose(
            got[f"instance::{name}"], expected[name][:n], rtol=0, atol=ECOS_CSV_ATOL, err_msg=name
        )
    assert_allclose(got["instance::tau"][1:], np.where(np.arange(1, n) <= 50, 0.01, -0.02))


# -- 6. the cross-check bundles of the Makefile -----------------------------------------------

# The 200 Hz RK4 of Co-Simulation: measured 1.3e-5 to 6.8e-5 of the ranges, as the
# pythonfmu editions' bundles (tests/packaging/test_crosscheck_fmi3.py); the lower
# bound shows it is the RK4 that ran.  CVode at RelTol 1e-10 in Model Exchange:
# measured 3.9e-8 to 1.6e-7 -> below 1e-6, 40 times below the RK4's smallest.
CS_RELATIVE = (1e-6, 1e-3)
ME_MAX_RELATIVE = 1e-6


def _makefile_crosscheck_commands() -> list[tuple[str, str]]:
    """(--fmu, --type) of each line of the Makefile's ``crosscheck`` recipe."""
    text = (ROOT / "Makefile").read_text()
    recipe = re.search(r"^crosscheck:.*\n((?:\t.*\n)+)", text, re.MULTILINE)
    assert recipe, "no crosscheck target in the Makefile"
    variables = dict(re.findall(r"^(\w+)\s*:?=\s*(\S+)", text, re.MULTILINE))
    out = []
    for line in recipe.group(1).splitlines():
        assert "-m fmu_src.packaging.crosscheck" in line, line
        fmu = re.search(r"--fmu (\S+)", line).group(1)
        fmu = re.sub(r"\$\((\w+)\)", lambda m: variables[m.group(1)], fmu)
        kind = re.search(r"--type (cs|me)", line)
        out.append((fmu, kind.group(1) if kind else "cs"))
    return out


NATIVE_BUNDLES = [
    ("build/native/FurutaPendulum.fmu", "cs"),
    ("build/native/FurutaPendulum.fmu", "me"),
    ("build/native/fmi3/FurutaPendulum.fmu", "cs"),
    ("build/native/fmi3/FurutaPendulum.fmu", "me"),
]


def test_makefile_crosscheck_makes_the_native_bundles():
    commands = _makefile_crosscheck_commands()
    assert set(NATIVE_BUNDLES) <= set(commands), commands
    assert len(commands) == len(set(commands)) == 7  # and the pythonfmu editions' three


@pytest.mark.slow
def test_native_cross_check_bundles_pass_their_check(tmp_path):
    """The Makefile's native lines, run into tmp_path: each bundle passes its own check
    (exit status 0), lies where the rules put it, and fmpy's vendor validation finds
    no problem in the tree."""
    from fmpy import platform, read_model_description

    from fmu_src.packaging import crosscheck as xc

    version = metadata.version("furuta-smc-ann")
    for fmu, kind in NATIVE_BUNDLES:
        _need(ROOT / fmu)
        p = subprocess.run(
            [
                sys.executable,
                "-m",
                "fmu_src.packaging.crosscheck",
                "--fmu",
                str(ROOT / fmu),
                "--type",
                kind,
                "--out",
                str(tmp_path),
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
        )
        assert p.returncode == xc.EXIT_PASS, p.stdout + p.stderr
        fmi = read_model_description(str(ROOT / fmu)).fmiVersion
        model_dir = (
            tmp_path / "fmus" / fmi / kind / platform / "furuta-smc-ann-native" / version / MODEL
        )
        assert f"cross-check bundle PASSED: {model_dir}" in p.stdout
        assert sorted(c.name for c in model_dir.iterdir()) == sorted(
            [f"{MODEL}.fmu", f"{MODEL}_in.csv", f"{MODEL}_ref.csv", f"{MODEL}_ref.opt", "README.md"]
        )
        assert (model_dir / f"{MODEL}.fmu").read_bytes() == (ROOT / fmu).read_bytes()
        readme = (model_dir / "README.md").read_text()
        assert "native edition" in readme and "Python 3 interpreter" not in readme
        verdict = xc.check_bundle(model_dir)
        assert verdict.passed, verdict.summary()
        assert [r.outlier_fraction for r in verdict.runs] == [0.0, 0.0]
        for name, rel in verdict.runs[0].relative_deviation.items():
            if name == "tau_applied":  # the held input itself (no limit at the defaults),
                # as fmpy's input interpolation applies it: up to an ulp of the torque
                assert verdict.runs[0].max_deviation[name] <= 4 * np.spacing(0.01), (fmu, rel)
            elif kind == "cs":
                assert CS_RELATIVE[0] < rel <= CS_RELATIVE[1], (fmu, name, rel)
            else:
                assert rel < ME_MAX_RELATIVE, (fmu, name, rel)
    assert sorted(c.name for c in tmp_path.iterdir()) == ["fmus"]
    vendor = subprocess.run(
        [sys.executable, "-m", "fmpy.cross_check.validate_vendor_repo", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert vendor.returncode == 0 and "0 problems found" in vendor.stdout, vendor.stdout
    assert "Validated 4 FMUs" in vendor.stdout


def test_universal_macho_refuses_what_is_no_pair_of_thin_slices():
    """The fat writer's own checks: a slice that is no thin 64-bit Mach-O, or two slices
    of one CPU type (lipo's refusals too), are errors that name the problem."""
    from fmu_src.packaging.native.toolchain import universal_macho

    thin = (
        _binaries("fmi3")["x86_64-darwin"]
        if NATIVE["fmi3"].is_file()
        else pytest.skip("build/native/fmi3 not built")
    )
    with pytest.raises(ValueError, match="not a thin 64-bit Mach-O"):
        universal_macho([thin, b"\x7fELF" + bytes(28)])
    with pytest.raises(ValueError, match="two slices of CPU type"):
        universal_macho([thin, thin])
    with pytest.raises(ValueError, match="at least one slice"):
        universal_macho([])
    fat = UniversalMachO(universal_macho([thin]))
    assert fat.cpu == ("x86_64",) and fat.exports() == MachO(thin).exports()
