"""The native editions: C generated from the model's Python, compiled for every platform.

May import the standard library, fmpy (its FMI headers) and the packages the
build stages (``furuta_model``, ``furuta_fmi``, ``furuta_fmus``: imported from
the staged tree, when an FMU is built); it runs ``python -m ziglang``.

* :mod:`.translate`: the model's Python functions in C, operation for operation;
* :mod:`.generate`: ``model_config.h`` and ``model.c`` from ``furuta_model``
  and the variable table;
* :mod:`.description`: the modelDescription.xml (and FMI 3.0's
  ``sources/buildDescription.xml``) from the table;
* :mod:`.toolchain`: zig's C compiler, one pinned toolchain for every target.

The FMI framework the generated model plugs into is C in
``fmu_src/embedded/furuta_fmi/native/``, written once per FMI version.
:func:`native_members` puts an FMU's members together; the build pipeline
(:mod:`fmu_src.packaging.build`) dates, documents and stamps them like every
other edition's.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from .description import build_description, fmi2_model_description, fmi3_model_description
from .generate import generate
from .toolchain import compile_all

#: The C framework in the source tree.
FRAMEWORK = Path("fmu_src", "embedded", "furuta_fmi", "native")
#: The framework's FMI API, one file per version; every other file is shared.
API = {2: "fmi2Functions.c", 3: "fmi3Functions.c"}
#: A placeholder the build's dating step replaces (:mod:`fmu_src.packaging.generation_date`).
UNDATED = "1980-01-01T00:00:00Z"


def source_files(fmi_version: int, root: Path, model: str) -> dict[str, bytes]:
    """The C sources of the native FMU of ``model`` and ``fmi_version``: the framework and the
    generated model."""
    framework = root / FRAMEWORK
    other = {API[v] for v in API if v != fmi_version}
    files = {
        p.name: p.read_bytes()
        for p in sorted(framework.iterdir())
        if p.suffix in (".c", ".h") and p.name not in other
    }
    files.update({name: text.encode() for name, text in generate(model).items()})
    return dict(sorted(files.items()))


def native_members(table, fmi_version: int, root: Path, interfaces=None) -> dict[str, bytes]:
    """modelDescription.xml, ``sources/`` and ``binaries/`` of the native FMU of ``table``
    offering ``interfaces`` (default: Co-Simulation and Model Exchange)."""
    sources = source_files(fmi_version, root, table.model_identifier)
    c_files = [name for name in sources if name.endswith(".c")]
    members = {}
    if fmi_version == 2:
        members["modelDescription.xml"] = fmi2_model_description(
            table, UNDATED, c_files, interfaces
        )
    else:
        members["modelDescription.xml"] = fmi3_model_description(table, UNDATED, interfaces)
        members["sources/buildDescription.xml"] = build_description(table, c_files)
    with tempfile.TemporaryDirectory(prefix="native-sources-") as tmp:
        folder = Path(tmp)
        for name, data in sources.items():
            (folder / name).write_bytes(data)
        members.update(compile_all(fmi_version, folder, c_files, table.model_identifier))
    members.update({f"sources/{name}": data for name, data in sources.items()})
    return members


__all__ = ["API", "FRAMEWORK", "native_members", "source_files"]
