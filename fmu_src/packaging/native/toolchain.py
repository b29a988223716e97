"""Compile the native edition for every platform with one pinned toolchain: zig's C compiler.

The registry package ``ziglang`` (pinned in ``pyproject.toml``) carries a clang
and the C libraries of every target below, so one machine builds them all:
``python -m ziglang cc -target <triple>``.  The flags keep the translation's
order of operations (``-ffp-contract=off``, no fast-math: the generated
``model.c`` refuses ``-ffast-math`` and switches contraction off itself, for
importers that compile the sources with other flags) and export nothing but
the FMI functions (``-fvisibility=hidden``; the FMI headers mark those).

=================  ==============  =========================  ==========
FMI 2.0 platform   FMI 3.0         zig target                 binary
=================  ==============  =========================  ==========
``linux64``        x86_64-linux    x86_64-linux-gnu.2.17      ``.so``
(none)             aarch64-linux   aarch64-linux-gnu.2.17     ``.so``
``win64``          x86_64-windows  x86_64-windows-gnu         ``.dll``
``darwin64``       x86_64-darwin   x86_64-macos               ``.dylib``
(universal)        aarch64-darwin  aarch64-macos              ``.dylib``
=================  ==============  =========================  ==========

glibc 2.17 is the oldest the Linux binaries need (CentOS 7, manylinux2014).

FMI 2.0 has one ``darwin64`` folder for every Mac, so its dylib is a universal
(fat) Mach-O: the x86_64 and the arm64 slice, each built by zig as for FMI 3.0,
behind the fat header that Apple's ``lipo`` writes (:func:`universal_macho`),
so that a tool on Apple silicon loads its own slice.
"""

from __future__ import annotations

import struct
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path


class CompileError(RuntimeError):
    """The C compiler refused the native edition's sources."""


@dataclass(frozen=True)
class Target:
    """One platform binary of a native FMU."""

    folder: str  #: the FMU's binaries/<folder>
    triple: str  #: zig's -target
    suffix: str  #: .so, .dll, .dylib
    #: further zig targets built alike and joined with ``triple``'s into one universal Mach-O
    also: tuple[str, ...] = ()

    @property
    def is_linux(self) -> bool:
        return "linux" in self.triple


TARGETS = {
    2: (
        Target("linux64", "x86_64-linux-gnu.2.17", ".so"),
        Target("win64", "x86_64-windows-gnu", ".dll"),
        Target("darwin64", "x86_64-macos", ".dylib", also=("aarch64-macos",)),
    ),
    3: (
        Target("x86_64-linux", "x86_64-linux-gnu.2.17", ".so"),
        Target("aarch64-linux", "aarch64-linux-gnu.2.17", ".so"),
        Target("x86_64-windows", "x86_64-windows-gnu", ".dll"),
        Target("x86_64-darwin", "x86_64-macos", ".dylib"),
        Target("aarch64-darwin", "aarch64-macos", ".dylib"),
    ),
}

#: Flags of every build: C99, optimised, the Python's order of operations, FMI exports only.
#: ``-s``: no debug information, hence no ``.pdb`` beside the DLL and the same bytes from
#: every build of the same sources.
CFLAGS = (
    "-std=c99",
    "-O2",
    "-s",
    "-ffp-contract=off",
    "-fno-fast-math",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-Werror",
)


def zig_cc() -> list[str]:
    """The compiler command: the ``ziglang`` package's zig, run by this Python."""
    return [sys.executable, "-m", "ziglang", "cc"]


def fmi_include_dir() -> Path:
    """The FMI 2.0 and 3.0 headers: fmpy's copy (the pinned fmpy ships them in ``c-code``)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


#: The fat header's magic (``FAT_MAGIC`` of ``<mach-o/fat.h>``; the header is big-endian).
FAT_MAGIC = 0xCAFEBABE
#: A thin 64-bit Mach-O's magic (``MH_MAGIC_64``; little-endian on x86_64 and arm64).
MH_MAGIC_64 = 0xFEEDFACF
#: Each slice starts at a multiple of 2**FAT_ALIGN bytes: 16 KiB, arm64's page size and
#: what ``lipo`` uses for arm64 (x86_64's 4 KiB pages divide it).
FAT_ALIGN = 14


def universal_macho(slices: list[bytes]) -> bytes:
    """The universal (fat) Mach-O of the thin 64-bit ``slices``, as ``lipo -create`` lays it out.

    ``fat_header`` (magic, number of slices), then one ``fat_arch`` per slice (CPU type and
    subtype copied from the slice's own header, offset, size, alignment as a power of two),
    all big-endian 32-bit; each slice at the next multiple of ``2**FAT_ALIGN``, zeros
    between.  The bytes follow from the slices alone (no time stamp): reproducible.
    """
    if not slices:
        raise ValueError("a universal Mach-O needs at least one slice")
    arches, offset = [], 1 << FAT_ALIGN
    header_size = 8 + 20 * len(slices)
    for data in slices:
        magic, cputype, cpusubtype = struct.unpack_from("<Iii", data, 0)
        if magic != MH_MAGIC_64:
            raise ValueError(f"slice magic {magic:#x} is not a thin 64-bit Mach-O")
        if any(cputype == a[0] for a in arches):
            raise ValueError(f"two slices of CPU type {cputype:#x}")
        arches.append((cputype, cpusubtype, offset, len(data), FAT_ALIGN))
        offset += -(-len(data) >> FAT_ALIGN) << FAT_ALIGN  # next aligned offset
    assert header_size <= 1 << FAT_ALIGN
    out = bytearray(struct.pack(">II", FAT_MAGIC, len(slices)))
    for arch in arches:
        out += struct.pack(">iiIII", *arch)
    for (_, _, at, _, _), data in zip(arches, slices):
        out += bytes(at - len(out)) + data
    return bytes(out)


def compile_target(target: Target, sources: Path, c_files, identifier: str) -> bytes:
    """The binary of ``target`` built from ``c_files`` in the folder ``sources``
    (with ``target.also``: the universal Mach-O of its slices, :func:`universal_macho`).

    The compiler runs in ``sources`` on relative names, and a dylib is named
    ``@rpath/<identifier>.dylib`` (not after the temporary output path), so that
    no build path reaches a binary: two builds of the same sources give the same bytes.
    """
    if target.also:
        return universal_macho(
            [
                compile_target(
                    Target(target.folder, triple, target.suffix), sources, c_files, identifier
                )
                for triple in (target.triple, *target.also)
            ]
        )
    with tempfile.TemporaryDirectory(prefix="zig-") as tmp:
        name = f"{identifier}{target.suffix}"
        out = Path(tmp) / name
        command = [
            *zig_cc(),
            "-target",
            target.triple,
            *CFLAGS,
            "-shared",
            "-I",
            ".",
            "-I",
            str(fmi_include_dir()),
            "-o",
            str(out),
            *c_files,
        ]
        if target.is_linux:
            command += ["-fPIC", "-lm"]
        if target.suffix == ".dylib":
            command.append(f"-Wl,-install_name,@rpath/{name}")
        done = subprocess.run(command, capture_output=True, text=True, cwd=sources)
        if done.returncode != 0 or not out.is_file():
            raise CompileError(
                f"zig cc -target {target.triple} failed "
                f"(exit {done.returncode}):\n{done.stderr.strip()}"
            )
        return out.read_bytes()


def compile_all(fmi_version: int, sources: Path, c_files, identifier: str) -> dict[str, bytes]:
    """``{"binaries/<folder>/<identifier><suffix>": bytes}`` for every target of ``fmi_version``."""
    targets = TARGETS[fmi_version]
    with ThreadPoolExecutor(max_workers=2) as pool:
        binaries = list(
            pool.map(lambda t: compile_target(t, sources, c_files, identifier), targets)
        )
    return {f"binaries/{t.folder}/{identifier}{t.suffix}": b for t, b in zip(targets, binaries)}


__all__ = [
    "CFLAGS",
    "CompileError",
    "FAT_ALIGN",
    "FAT_MAGIC",
    "MH_MAGIC_64",
    "TARGETS",
    "Target",
    "compile_all",
    "compile_target",
    "fmi_include_dir",
    "universal_macho",
    "zig_cc",
]
