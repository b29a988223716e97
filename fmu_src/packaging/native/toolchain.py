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
(none)             aarch64-darwin  aarch64-macos              ``.dylib``
=================  ==============  =========================  ==========

glibc 2.17 is the oldest the Linux binaries need (CentOS 7, manylinux2014).
"""

from __future__ import annotations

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

    folder: str      #: the FMU's binaries/<folder>
    triple: str      #: zig's -target
    suffix: str      #: .so, .dll, .dylib

    @property
    def is_linux(self) -> bool:
        return "linux" in self.triple


TARGETS = {
    2: (Target("linux64", "x86_64-linux-gnu.2.17", ".so"),
        Target("win64", "x86_64-windows-gnu", ".dll"),
        Target("darwin64", "x86_64-macos", ".dylib")),
    3: (Target("x86_64-linux", "x86_64-linux-gnu.2.17", ".so"),
        Target("aarch64-linux", "aarch64-linux-gnu.2.17", ".so"),
        Target("x86_64-windows", "x86_64-windows-gnu", ".dll"),
        Target("x86_64-darwin", "x86_64-macos", ".dylib"),
        Target("aarch64-darwin", "aarch64-macos", ".dylib")),
}

#: Flags of every build: C99, optimised, the Python's order of operations, FMI exports only.
#: ``-s``: no debug information, hence no ``.pdb`` beside the DLL and the same bytes from
#: every build of the same sources.
CFLAGS = ("-std=c99", "-O2", "-s", "-ffp-contract=off", "-fno-fast-math",
          "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror")


def zig_cc() -> list[str]:
    """The compiler command: the ``ziglang`` package's zig, run by this Python."""
    return [sys.executable, "-m", "ziglang", "cc"]


def fmi_include_dir() -> Path:
    """The FMI 2.0 and 3.0 headers: fmpy's copy (the pinned fmpy ships them in ``c-code``)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_target(target: Target, sources: Path, c_files, identifier: str) -> bytes:
    """The binary of ``target`` built from ``c_files`` in the folder ``sources``.

    The compiler runs in ``sources`` on relative names, and a dylib is named
    ``@rpath/<identifier>.dylib`` (not after the temporary output path), so that
    no build path reaches a binary: two builds of the same sources give the same bytes.
    """
    with tempfile.TemporaryDirectory(prefix="zig-") as tmp:
        name = f"{identifier}{target.suffix}"
        out = Path(tmp) / name
        command = [*zig_cc(), "-target", target.triple, *CFLAGS, "-shared",
                   "-I", ".", "-I", str(fmi_include_dir()), "-o", str(out), *c_files]
        if target.is_linux:
            command += ["-fPIC", "-lm"]
        if target.suffix == ".dylib":
            command.append(f"-Wl,-install_name,@rpath/{name}")
        done = subprocess.run(command, capture_output=True, text=True, cwd=sources)
        if done.returncode != 0 or not out.is_file():
            raise CompileError(f"zig cc -target {target.triple} failed "
                               f"(exit {done.returncode}):\n{done.stderr.strip()}")
        return out.read_bytes()


def compile_all(fmi_version: int, sources: Path, c_files, identifier: str) -> dict[str, bytes]:
    """``{"binaries/<folder>/<identifier><suffix>": bytes}`` for every target of ``fmi_version``."""
    targets = TARGETS[fmi_version]
    with ThreadPoolExecutor(max_workers=2) as pool:
        binaries = list(pool.map(
            lambda t: compile_target(t, sources, c_files, identifier), targets))
    return {f"binaries/{t.folder}/{identifier}{t.suffix}": b for t, b in zip(targets, binaries)}


__all__ = ["CFLAGS", "CompileError", "TARGETS", "Target", "compile_all", "compile_target",
           "fmi_include_dir", "zig_cc"]
