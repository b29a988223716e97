"""Build step: give every module embedded in an FMU a name unique to its build.

A pythonfmu FMU runs in its host's ``sys.modules``: two FMUs whose embedded
modules share a name (``furuta_model``, ``pythonfmu``, ...) would both run the
copy imported first, and so would an FMU in a host that imported the working
tree's modules.  :func:`isolate_modules` rewrites a built FMU so that each
top-level module and package under ``resources/`` is renamed to
``<name>_<digest>``, where ``<digest>`` is a hash of all the embedded files:
the same sources give the same names (and the same GUID), any change gives
others.  Imports are rewritten on the syntax tree:

* ``from furuta_model.dynamics import x`` -> ``from furuta_model_<d>.dynamics import x``
* ``import furuta_model`` -> ``import furuta_model_<d> as furuta_model``

so the code keeps its local names.  ``resources/slavemodule.txt`` (what
pythonfmu's binary imports) names the renamed slave module.  Relative imports
need no change; ``import a.b`` of an embedded package (which would bind the
renamed top-level name) is refused, as is any other reference that cannot be
rewritten safely.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import PurePosixPath

RESOURCES = "resources/"
SLAVE_MODULE_FILE = RESOURCES + "slavemodule.txt"
DIGEST_LENGTH = 12  # hex digits: 48 bits, no collision between builds in practice


class IsolationError(ValueError):
    """An embedded module cannot be renamed safely."""


def embedded_top_level(names: list[str]) -> set[str]:
    """Top-level module and package names under ``resources/`` of an FMU archive."""
    found = set()
    for name in names:
        if not name.startswith(RESOURCES):
            continue
        parts = PurePosixPath(name[len(RESOURCES) :]).parts
        if len(parts) == 1 and parts[0].endswith(".py"):
            found.add(parts[0][:-3])
        elif len(parts) == 2 and parts[1] == "__init__.py":
            found.add(parts[0])
    return found


def content_digest(files: dict[str, bytes]) -> str:
    """Hash of the embedded files (names and bytes) as a hex string."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + len(files[name]).to_bytes(8, "little") + files[name])
    return digest.hexdigest()[:DIGEST_LENGTH]


def _line_offsets(source: bytes) -> list[int]:
    offsets, total = [0], 0
    for line in source.splitlines(keepends=True):
        total += len(line)
        offsets.append(total)
    return offsets


def rewrite_imports(source: bytes, renames: dict[str, str], filename: str) -> bytes:
    """Return ``source`` with the imports of the modules in ``renames`` rewritten."""
    tree = ast.parse(source, filename=filename)
    offsets = _line_offsets(source)
    edits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            root, _, rest = node.module.partition(".")
            if root in renames:
                new = ast.ImportFrom(
                    module=renames[root] + ("." + rest if rest else ""), names=node.names, level=0
                )
                edits.append((node, new))
        elif isinstance(node, ast.Import):
            aliases, changed = [], False
            for alias in node.names:
                root, dot, _ = alias.name.partition(".")
                if root in renames:
                    if dot:
                        raise IsolationError(
                            f"{filename}:{node.lineno}: 'import {alias.name}' binds the "
                            f"top-level name {root!r}; use 'from {root}... import ...'"
                        )
                    aliases.append(ast.alias(name=renames[root], asname=alias.asname or root))
                    changed = True
                else:
                    aliases.append(alias)
            if changed:
                edits.append((node, ast.Import(names=aliases)))
    # Replace from the end so that earlier offsets stay valid (ast offsets are UTF-8 bytes).
    edits.sort(key=lambda e: (e[0].lineno, e[0].col_offset), reverse=True)
    out = source
    for node, new in edits:
        start = offsets[node.lineno - 1] + node.col_offset
        end = offsets[node.end_lineno - 1] + node.end_col_offset
        out = out[:start] + ast.unparse(new).encode() + out[end:]
    return out


def _check_no_old_imports(source: bytes, old: set[str], filename: str) -> None:
    for node in ast.walk(ast.parse(source, filename=filename)):
        names = []
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            if name.partition(".")[0] in old:
                raise IsolationError(f"{filename}:{node.lineno}: import of {name!r} left unrenamed")


def renamed_member(name: str, renames: dict[str, str]) -> str:
    """Archive member ``name`` after the renames of the top-level modules."""
    if not name.startswith(RESOURCES) or name == SLAVE_MODULE_FILE:
        return name
    parts = list(PurePosixPath(name[len(RESOURCES) :]).parts)
    top = parts[0][:-3] if len(parts) == 1 and parts[0].endswith(".py") else parts[0]
    if top in renames:
        parts[0] = renames[top] + (".py" if len(parts) == 1 else "")
    return RESOURCES + "/".join(parts)


def isolate_files(files: dict[str, bytes]) -> tuple[dict[str, bytes], dict[str, str]]:
    """Renamed archive members and the renames (old top-level name -> new).

    ``files`` maps every member name of the FMU to its bytes; members outside
    ``resources/`` pass unchanged.
    """
    resources = {n: b for n, b in files.items() if n.startswith(RESOURCES)}
    digest = content_digest(resources)
    renames = {name: f"{name}_{digest}" for name in sorted(embedded_top_level(list(files)))}
    if not renames:
        raise IsolationError("the FMU embeds no Python module under resources/")
    out = {}
    for name, data in files.items():
        if not name.startswith(RESOURCES) or name == SLAVE_MODULE_FILE:
            out[name] = data
            continue
        new_name = renamed_member(name, renames)
        if name.endswith(".py"):
            data = rewrite_imports(data, renames, name)
            _check_no_old_imports(data, set(renames), name)
        out[new_name] = data
    slave = files.get(SLAVE_MODULE_FILE, b"").decode().strip()
    if slave not in renames:
        raise IsolationError(f"{SLAVE_MODULE_FILE} names {slave!r}, not an embedded module")
    out[SLAVE_MODULE_FILE] = renames[slave].encode()
    return out, renames


def isolate_modules(members: dict[str, bytes]) -> dict[str, bytes]:
    """The archive ``members`` with its embedded modules renamed (a build step)."""
    return isolate_files(members)[0]
