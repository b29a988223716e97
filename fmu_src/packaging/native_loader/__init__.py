"""Build step: put a native loader in front of pythonfmu's linux64 binary.

May import the standard library and fmpy (for its copy of the FMI C headers);
compiles the C sources beside this file with gcc.

pythonfmu's ``binaries/linux64/<id>.so`` (FMI 3: ``binaries/x86_64-linux/``) is not
linked to libpython.  In a Python host that is fine; a native FMI tool has no interpreter
to give it, and fails with ``undefined symbol: _Py_NoneStruct`` (or crashes).
:func:`install_loader` rewrites a built FMU (its members, a build step) so that

* ``binaries/linux64/<id>.so`` is a small C library compiled here: it finds
  and loads a CPython (see ``find_python.c`` for the order of search), sets
  that interpreter's home, then loads the original binary and forwards every
  FMI function to it;
* the original binary is kept beside it as ``<id>.pythonfmu.so``.

The forwarders are generated from the FMI headers that fmpy ships (typed C,
one function per FMI function the original binary exports), so FMI 2.0 and
FMI 3.0 binaries get the same treatment.  Windows is left alone: pythonfmu's
DLL links ``python3.dll`` already.

Needs ``gcc`` (or ``$CC``) and ``nm`` at build time; the loader is linked
against the oldest glibc symbol versions that it needs, so it loads wherever
pythonfmu's own binary does.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: The binaries folder of 64-bit Linux, by FMI version (FMI 3.0 renamed the platforms).
PLATFORM_DIRS = {2: "binaries/linux64", 3: "binaries/x86_64-linux"}
#: Suffix of the original pythonfmu binary inside the FMU.
BACKEND_SUFFIX = ".pythonfmu.so"


class LoaderBuildError(RuntimeError):
    """The native loader cannot be built (no compiler, an unknown FMI function, ...)."""


# -- what the loader records about the build's interpreter ---------------------


def build_libpython() -> tuple[str, str]:
    """Path of the building interpreter's shared libpython and its home ("" if static).

    A venv's interpreter reports its base installation's values.
    """
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return "", ""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    path = os.path.join(libdir, soname)
    if not (libdir and soname and os.path.isfile(path)):
        return "", ""
    return path, sys.base_prefix


# -- generating the forwarders -------------------------------------------------

#: FMI 3.0 functions that pythonfmu3 0.3 implements by throwing a C++ exception
#: through the C interface (std::terminate: the host aborts).  The loader
#: answers them itself: a message at status error to the instance's logger and
#: fmi3Error (NULL for the instantiation), never a call into the binary.
PYTHONFMU3_ABORTING = {
    **{
        f"fmi3{op}{t}": f"this FMU has no {t} variables"
        for op in ("Get", "Set")
        for t in ("Float32", "Int8", "UInt8", "Int16", "UInt16", "Binary", "Clock")
    },
    **{
        f"fmi3{op}{what}": "this FMU has no clocks"
        for op in ("Get", "Set")
        for what in ("IntervalDecimal", "IntervalFraction", "ShiftDecimal", "ShiftFraction")
    },
    "fmi3ActivateModelPartition": "this FMU has no clocks (no Scheduled Execution)",
    "fmi3EvaluateDiscreteStates": "this FMU has no discrete states",
    "fmi3GetAdjointDerivative": "this FMU provides no adjoint derivatives",
    "fmi3GetNumberOfVariableDependencies": "this FMU declares its dependencies in the "
    "modelDescription only",
    "fmi3GetVariableDependencies": "this FMU declares its dependencies in the "
    "modelDescription only",
    "fmi3InstantiateScheduledExecution": "this FMU has no Scheduled Execution interface",
}

_TYPEDEF = re.compile(r"typedef\s+([\w\s\*]+?)\s*\b(fmi[23]\w+)TYPE\s*\(([^)]*)\)\s*;", re.S)
_SPECIAL = {
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi3GetVersion",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
}


def _parameters(text: str) -> list[tuple[str, bool]]:
    """(type, is_array) of each parameter of a C prototype's parameter list."""
    text = " ".join(text.split())
    if text in ("", "void"):
        return []
    params = []
    for raw in text.split(","):
        raw = raw.strip()
        is_array = raw.endswith("[]")
        raw = raw[:-2].strip() if is_array else raw
        words = re.findall(r"\w+", raw)
        if len([w for w in words if w != "const"]) >= 2:  # "type name": drop the name
            raw = raw[: raw.rfind(words[-1])].rstrip()
        params.append((raw, is_array))
    return params


def function_types(header: str) -> dict[str, tuple[str, list[tuple[str, bool]]]]:
    """Return type and parameters of every ``fmiXxxTYPE`` typedef in ``header``."""
    found = {}
    for match in _TYPEDEF.finditer(header):
        ret, name, params = match.groups()
        found[name] = (" ".join(ret.split()), _parameters(params))
    return found


def forwarders_source(
    fmi: int,
    exported: list[str],
    header: str,
    backend_name: str,
    refused: dict[str, str] | None = None,
) -> str:
    """C source of the loader's FMI functions for an ``fmi``-version binary.

    ``refused`` maps functions the loader answers itself (see
    :data:`PYTHONFMU3_ABORTING`) to the reason it logs.
    """
    refused = {n: r for n, r in (refused or {}).items() if n in exported}
    types = function_types(header)
    unknown = sorted(set(exported) - set(types))
    if unknown:
        raise LoaderBuildError(f"no prototype in the FMI {fmi} header for {', '.join(unknown)}")
    status = f"fmi{fmi}Status"
    lines = [
        f'#include "fmi{fmi}FunctionTypes.h"',
        '#include "find_python.h"',
        f'#define BACKEND_NAME "{backend_name}"',
        f"#define FMI_VERSION {fmi}",
        '#define EXPORT __attribute__((visibility("default")))',
        "",
    ]
    pointers, resolve, bodies = [], [], []
    for name in exported:
        ret, params = types[name]
        pointers.append(f"static {name}TYPE *p_{name};")
        resolve.append(
            f'    if (!(p_{name} = ({name}TYPE *)furuta_backend_symbol(backend, "{name}"))) '
            f'missing = "{name}";'
        )
        lines.append(f"#define HAVE_{name} 1")
        if name in refused:
            lines.append(f"#define REFUSE_{name} {_c_string(refused[name])}")
        if name in _SPECIAL:
            continue
        args = ", ".join(f"a{i}" for i in range(len(params)))
        decl = ", ".join(f"{t} a{i}{'[]' if arr else ''}" for i, (t, arr) in enumerate(params))
        if name in refused:
            if ret != status or not params or params[0][0] != f"fmi{fmi}Instance":
                raise LoaderBuildError(f"{name} cannot be refused by the loader")
            unused = "".join(f"    (void)a{i};\n" for i in range(1, len(params)))
            body = f'{unused}    refuse(a0, "{name}", REFUSE_{name});\n    return fmi{fmi}Error;'
        elif name == "fmi3FreeInstance":
            # The backend may log while it frees: its watch goes after it.
            body = "    if (p_fmi3FreeInstance) p_fmi3FreeInstance(a0);\n    forget_instance(a0);"
        elif ret == "void":
            body = f"    if (p_{name}) p_{name}({args});"
        elif ret == status and params and params[0][0] in ("fmi2Component", "fmi3Instance"):
            # An error the backend logged during the call is returned (loader_common.inc).
            body = (
                f"    Watch *w = watch_begin(a0);\n"
                f"    {status} s = p_{name} ? p_{name}({args}) : {status[:-6]}Error;\n"
                f"    return ({status})watch_end(w, (int)s);"
            )
        elif ret == status:
            body = f"    return p_{name} ? p_{name}({args}) : {status[:-6]}Error;"
        else:
            raise LoaderBuildError(f"{name} returns {ret}: no forwarding rule")
        bodies.append(f"EXPORT {ret} {name}({decl or 'void'})\n{{\n{body}\n}}\n")
    lines += pointers
    lines += [
        "",
        "static const char *resolve_all(void *backend)",
        "{",
        "    const char *missing = NULL;",
        *resolve,
        "    return missing;",
        "}",
        "",
    ]
    lines.append(f'#include "loader_fmi{fmi}.inc"')
    lines.append("")
    lines += bodies
    return "\n".join(lines)


# -- compiling -------------------------------------------------------------------


def _exported_fmi_functions(binary: Path) -> list[str]:
    """FMI functions the binary exports (``nm -D --defined-only``)."""
    try:
        out = subprocess.run(
            ["nm", "-D", "--defined-only", str(binary)], check=True, capture_output=True, text=True
        ).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise LoaderBuildError(f"cannot list the symbols of {binary}: {exc}") from exc
    names = {line.split()[-1] for line in out.splitlines() if line.strip()}
    return sorted(n for n in names if re.fullmatch(r"fmi[23][A-Z]\w*", n))


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def fmi_headers() -> Path:
    """Folder of the FMI 2.0/3.0 C headers (fmpy ships them in ``c-code/``)."""
    import fmpy  # a build-time dependency, installed with the project

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compile_loader(
    backend: Path, fmi: int, backend_name: str, out: Path, refused: dict[str, str] | None = None
) -> None:
    """Compile the loader for the pythonfmu binary ``backend`` into ``out``."""
    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        raise LoaderBuildError(
            f"C compiler {compiler!r} not found: the FMUs' native loader "
            "needs gcc at build time (Debian: apt-get install gcc)"
        )
    headers = fmi_headers()
    header = (headers / f"fmi{fmi}FunctionTypes.h").read_text()
    source = forwarders_source(fmi, _exported_fmi_functions(backend), header, backend_name, refused)
    libpython, home = build_libpython()
    with tempfile.TemporaryDirectory(prefix="loader-") as tmp:
        generated = Path(tmp) / f"loader_fmi{fmi}.c"
        generated.write_text(source)
        # -s and a relative source name: no temporary path in the binary, so the
        # same sources give the same bytes (and the FMU the same GUID).
        cmd = [
            compiler,
            "-shared",
            "-fPIC",
            "-O2",
            "-s",
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-fvisibility=hidden",
            "-I",
            str(HERE),
            "-I",
            str(headers),
            f"-DFURUTA_BUILD_LIBPYTHON={_c_string(libpython)}",
            f"-DFURUTA_BUILD_PYTHONHOME={_c_string(home)}",
            "-include",
            str(HERE / "glibc_versions.h"),
            generated.name,
            str(HERE / "find_python.c"),
            "-o",
            str(Path(out).resolve()),
            "-ldl",
            "-lpthread",
        ]
        result = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        if result.returncode != 0:
            raise LoaderBuildError("compiling the native loader failed:\n" + result.stderr)


# -- rewriting the FMU -----------------------------------------------------------


def install_loader(
    members: dict[str, bytes],
    model_identifier: str,
    fmi: int,
    refused: dict[str, str] | None = None,
) -> dict[str, bytes]:
    """The archive ``members`` with ``<linux binaries>/<id>.so`` replaced by the loader.

    The original binary stays beside it as ``<id>.pythonfmu.so``.
    ``refused``: functions the loader answers with an error itself instead of
    forwarding them (default: for FMI 3.0, :data:`PYTHONFMU3_ABORTING`).
    """
    if refused is None:
        refused = PYTHONFMU3_ABORTING if fmi == 3 else {}
    platform_dir = PLATFORM_DIRS[fmi]
    original = f"{platform_dir}/{model_identifier}.so"
    backend_name = model_identifier + BACKEND_SUFFIX
    if original not in members:
        raise LoaderBuildError(f"the FMU has no {original}")
    with tempfile.TemporaryDirectory(prefix="loader-") as tmp:
        backend = Path(tmp) / backend_name
        backend.write_bytes(members[original])
        loader = Path(tmp) / f"{model_identifier}.so"
        compile_loader(backend, fmi, backend_name, loader, refused)
        return {
            **members,
            original: loader.read_bytes(),
            f"{platform_dir}/{backend_name}": members[original],
        }
