"""Check what the test suite needs beyond the venv, before ``make test`` runs it.

The Python packages come with the venv (``pip install -e '.[test]'``, ecos's
run bits by ``tools/ecos_run_bits.py``); this checks the rest, each with the
tests that need it and how to get it:

- gcc and nm (the FMUs' native loader, the C host of tests/packaging/test_native_host.py);
- ``unshare -m`` (hiding every libpython: tests/packaging/test_native_host.py);
- the venv's interpreter built with a shared libpython (a C host loads the FMU);
- another shared CPython 3.10+ and a shared CPython 3.9 under ~/.pyenv
  (FURUTA_FMU_LIBPYTHON selecting another interpreter, refusing a too old one);
- a statically linked /usr/bin/python3 (tests/packaging/test_python_hosts.py);
- libcosimpy, fmutool, ecospy's ``ecos`` with its run bit and tbb's libtbb.so.12;
- the native editions' other platforms: wine (the Windows binaries,
  tests/native/test_host_platforms.py), qemu-aarch64-static with an arm64 C library
  in /usr/aarch64-linux-gnu (the aarch64 binary), cmake (``fmpy compile`` of
  the source-code FMUs, tests/native/test_native_interop.py);
- chromium (headless: every page of the documentation site and each FMU's
  documentation page, tests/docs/test_browser.py).

It prints one line per prerequisite.  A missing one makes its tests skip with
the reason; with CI=true (``.ci/run``) a skip fails the run
(tests/ci_no_skip.py), so here a missing prerequisite is an error at once
(exit status 1) instead of a failure at the end of the suite.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

PYENV = Path.home() / ".pyenv" / "versions"


def _shared_libpython() -> bool:
    return bool(sysconfig.get_config_var("Py_ENABLE_SHARED"))


def _pyenv_libs(minors) -> list[Path]:
    return [lib for m in minors for lib in PYENV.glob(f"3.{m}.*/lib/libpython3.{m}.so.1.0")]


def _other_shared_python() -> bool:
    own = sys.version_info.minor
    return bool(_pyenv_libs(m for m in (10, 11, 12, 13) if m != own))


def _static_system_python() -> bool:
    exe = Path("/usr/bin/python3")
    if not exe.is_file():
        return False
    ldd = shutil.which("ldd") or "/usr/bin/ldd"
    try:
        out = subprocess.run([ldd, str(exe.resolve())], capture_output=True, text=True).stdout
    except OSError:
        return False
    return "libpython" not in out


def _unshare() -> bool:
    exe = shutil.which("unshare")
    return (
        exe is not None and subprocess.run([exe, "-m", "true"], capture_output=True).returncode == 0
    )


def _distribution_file(distribution: str, name: str, executable: bool = False) -> bool:
    try:
        files = metadata.files(distribution) or []
    except metadata.PackageNotFoundError:
        return False
    for entry in files:
        if entry.name == name:
            path = Path(entry.locate())
            return path.is_file() and (not executable or os.access(path, os.X_OK))
    return False


def _importable(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


def _wine() -> bool:
    return (
        any(shutil.which(n) for n in ("wine64", "wine")) or Path("/usr/lib/wine/wine64").is_file()
    )


def _qemu_aarch64() -> bool:
    return (
        shutil.which("qemu-aarch64-static") is not None
        and Path("/usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1").exists()
    )


def _cmake() -> bool:
    return (
        shutil.which("cmake", path=os.path.dirname(sys.executable)) is not None
        or shutil.which("cmake") is not None
    )


#: (what, check, how to get it)
CHECKS = [
    ("gcc", lambda: shutil.which(os.environ.get("CC", "gcc")) is not None, "apt-get install gcc"),
    ("nm", lambda: shutil.which("nm") is not None, "apt-get install binutils"),
    ("file", lambda: shutil.which("file") is not None, "apt-get install file"),
    (
        "llvm-objdump (Mach-O)",
        lambda: shutil.which("llvm-objdump") is not None,
        "apt-get install llvm",
    ),
    ("unshare -m", _unshare, "apt-get install util-linux (and root, or user namespaces)"),
    (
        "shared libpython of this interpreter",
        _shared_libpython,
        "a CPython built with --enable-shared (pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared)",
    ),
    (
        "another shared CPython 3.10+ under ~/.pyenv",
        _other_shared_python,
        "pyenv install 3.12 (with --enable-shared)",
    ),
    (
        "a shared CPython 3.9 under ~/.pyenv",
        lambda: bool(_pyenv_libs([9])),
        "pyenv install 3.9 (with --enable-shared)",
    ),
    (
        "statically linked /usr/bin/python3",
        _static_system_python,
        "Debian's python3 package (its interpreter is linked statically)",
    ),
    ("libcosimpy", lambda: _importable("libcosimpy"), "pip install -e '.[test]'"),
    (
        "fmutool",
        lambda: (
            shutil.which("fmutool", path=os.path.dirname(sys.executable)) is not None
            or shutil.which("fmutool") is not None
        ),
        "pip install -e '.[test]'",
    ),
    (
        "ecos (ecospy) with its run bit",
        lambda: _distribution_file("ecospy", "ecos", True),
        "pip install -e '.[test]' then python tools/ecos_run_bits.py",
    ),
    (
        "libtbb.so.12 (tbb)",
        lambda: _distribution_file("tbb", "libtbb.so.12"),
        "pip install -e '.[test]'",
    ),
    ("wine (Windows binaries)", _wine, "apt-get install wine64"),
    (
        "qemu-aarch64-static and an arm64 C library (aarch64 binaries)",
        _qemu_aarch64,
        "apt-get install qemu-user-static libc6-arm64-cross",
    ),
    ("cmake (fmpy compile)", _cmake, "pip install -e '.[test]'"),
    (
        "chromium (the documentation seen in a browser)",
        lambda: any(shutil.which(n) for n in ("chromium", "chromium-browser")),
        "apt-get install chromium",
    ),
    (
        "mkdocs and websocket-client (the documentation's tests)",
        lambda: _importable("mkdocs") and _importable("websocket"),
        "pip install -e '.[test]'",
    ),
]


def main() -> int:
    missing = []
    for what, check, fix in CHECKS:
        ok = bool(check())
        print(f"  {'ok     ' if ok else 'MISSING'} {what}" + ("" if ok else f"  ({fix})"))
        if not ok:
            missing.append(what)
    in_ci = os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")
    if missing:
        print(
            f"test prerequisites missing: {', '.join(missing)}; their tests "
            + ("fail under CI=true" if in_ci else "will skip with the reason"),
            file=sys.stderr,
        )
        return 1 if in_ci else 0
    print("test prerequisites: all present")
    return 0


if __name__ == "__main__":
    sys.exit(main())
