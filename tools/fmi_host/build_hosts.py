"""Cross-compile the native FMI hosts (fmi2_host.c, fmi3_host.c, and the closed-loop hosts
fmi2_loop_host.c, fmi3_loop_host.c) with zig.

    python tools/fmi_host/build_hosts.py TARGET OUT_DIR [HOST ...]

TARGET is a zig target: x86_64-windows-gnu (an .exe for wine), aarch64-linux-gnu
(for qemu-aarch64), x86_64-linux-gnu.2.17, ...  HOST is one of :data:`HOSTS` (default
all).  Prints the executables' paths.  The tests import ``build_host``.

-ffp-contract=off: clang (zig) would otherwise fuse a*b + c into an FMA on aarch64,
and the closed loop's feedback would differ from the x86_64 host's in the last bit.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
HOSTS = ("fmi2_host", "fmi3_host", "fmi2_loop_host", "fmi3_loop_host")


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2.0 and 3.0 headers (its package folder c-code/)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def build_host(host: str, target: str, out_dir: Path, timeout: float = 300) -> Path:
    """Compile tools/fmi_host/<host>.c for the zig ``target`` into out_dir; the executable.

    Raises subprocess.CalledProcessError (with zig's stderr) if the compilation fails.
    """
    windows = "windows" in target
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / f"{host}{'.exe' if windows else ''}"
    command = [
        sys.executable,
        "-m",
        "ziglang",
        "cc",
        "-target",
        target,
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-ffp-contract=off",
        "-I",
        str(fmi_headers()),
        str(HERE / f"{host}.c"),
        "-o",
        str(exe),
    ]
    if not windows and "macos" not in target:
        command.append("-ldl")
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    if result.returncode != 0:
        raise subprocess.CalledProcessError(
            result.returncode, command, result.stdout, result.stderr
        )
    for junk in (exe.with_suffix(".pdb"), exe.with_suffix(".lib")):  # zig's Windows extras
        junk.unlink(missing_ok=True)
    return exe


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    target, out_dir, hosts = argv[0], Path(argv[1]), argv[2:] or HOSTS
    for host in hosts:
        try:
            print(build_host(host, target, out_dir))
        except subprocess.CalledProcessError as exc:
            print(exc.stderr, file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
