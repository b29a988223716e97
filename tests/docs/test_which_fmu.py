"""The "Which FMU for my tool" section of docs/fmus/index.md says what the built FMUs hold.

Oracle: the built FMUs themselves (``make fmu``): the binary folders each ships,
read from the archive, and the CPU of the FMI 2.0 native edition's macOS
binary, read from its Mach-O header (thin: magic 0xfeedfacf then the CPU type;
universal: the big-endian fat header 0xcafebabe with one CPU type per slice).
When the build changes (a universal ``darwin64``, a new platform), this test
fails until the page says so: the page's ``darwin64`` note is the one place that
states the FMI 2.0 macOS binary's CPUs.
"""

from __future__ import annotations

import re
import struct
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "fmus" / "index.md"
#: Mach-O CPU types (mach/machine.h): CPU_TYPE_X86_64, CPU_TYPE_ARM64.
CPU = {0x01000007: "x86_64", 0x0100000C: "arm64"}
_PLATFORM = re.compile(
    r"`((?:linux|win|darwin)(?:32|64)|(?:x86_64|aarch64)-(?:linux|windows|darwin))`"
)


def _section() -> str:
    text = PAGE.read_text(encoding="utf-8")
    start = text.index("## Which FMU for my tool")
    return text[start : text.index("\n## ", start + 1)]


def _editions() -> dict[str, set[str]]:
    """path -> the binary folders the page's table of FMUs lists for it."""
    rows = {}
    for line in _section().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and re.fullmatch(r"`build/[\w/]+\.fmu`", cells[0]):
            platforms = set(_PLATFORM.findall(cells[4]))
            if platforms:
                rows[cells[0].strip("`")] = platforms
    return rows


def _shipped(fmu: Path) -> set[str]:
    with zipfile.ZipFile(fmu) as z:
        return {
            n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") >= 2
        }


def macho_cpus(data: bytes) -> list[str]:
    """The CPUs of a Mach-O file: one for a thin 64-bit file, one per slice of a universal one."""
    if data[:4] == b"\xca\xfe\xba\xbe":
        (count,) = struct.unpack(">I", data[4:8])
        return [
            CPU.get(struct.unpack(">i", data[8 + 20 * i : 12 + 20 * i])[0], "?")
            for i in range(count)
        ]
    if data[:4] == b"\xcf\xfa\xed\xfe":
        return [CPU.get(struct.unpack("<i", data[4:8])[0], "?")]
    raise ValueError("not a 64-bit Mach-O file")


def _need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path} is not built: run 'make fmu' (make test does it)")
    return path


def test_the_table_lists_the_binaries_each_fmu_ships():
    rows = _editions()
    assert set(rows) >= {
        "build/FurutaPendulum.fmu",
        "build/fmi3/FurutaPendulum.fmu",
        "build/native/FurutaPendulum.fmu",
        "build/native/fmi3/FurutaPendulum.fmu",
    }
    for path, platforms in rows.items():
        assert platforms == _shipped(_need(ROOT / path)), path


def test_the_darwin64_note_says_which_cpus_the_fmi2_macos_binary_has():
    fmu = _need(ROOT / "build" / "native" / "FurutaPendulum.fmu")
    with zipfile.ZipFile(fmu) as z:
        cpus = macho_cpus(z.read("binaries/darwin64/FurutaPendulum.dylib"))
    note = re.search(r'<span id="darwin64">(.*?)</span>', _section()).group(1)
    if cpus == ["x86_64"]:
        assert "x86_64 only" in note, note
    else:  # a universal binary: the page must name its slices and no longer say "only"
        assert "only" not in note and all(cpu in note for cpu in cpus), (cpus, note)


def test_every_test_the_section_cites_exists():
    cited = set(re.findall(r"`(tests/[\w/]+\.py)`", _section()))
    assert len(cited) >= 8
    assert [c for c in sorted(cited) if not (ROOT / c).is_file()] == []


@pytest.mark.parametrize(
    "data, cpus",
    [
        (b"\xcf\xfa\xed\xfe" + struct.pack("<i", 0x01000007) + bytes(24), ["x86_64"]),
        (b"\xcf\xfa\xed\xfe" + struct.pack("<i", 0x0100000C) + bytes(24), ["arm64"]),
        (
            b"\xca\xfe\xba\xbe"
            + struct.pack(">I", 2)
            + struct.pack(">iiIII", 0x01000007, 3, 4096, 100, 12)
            + struct.pack(">iiIII", 0x0100000C, 0, 8192, 100, 14),
            ["x86_64", "arm64"],
        ),
    ],
)
def test_the_mach_o_reader_tells_thin_from_universal(data, cpus):
    assert macho_cpus(data) == cpus


def test_the_mach_o_reader_refuses_another_file():
    with pytest.raises(ValueError, match="not a 64-bit Mach-O"):
        macho_cpus(b"\x7fELF" + bytes(28))
