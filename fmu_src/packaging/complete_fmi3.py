"""Build step: complete the FMI 3.0 modelDescription.xml that pythonfmu3 writes.

pythonfmu3 0.3.4 writes units and ``<UnitDefinitions>`` itself, but no
dependencies in the ModelStructure and a new random ``instantiationToken`` on
every build.

* :func:`complete_fmi3_model_description` adds ``dependencies`` on every
  ``<Output>`` and ``<ContinuousStateDerivative>`` (the continuous states and
  inputs it depends on) and on the ``<InitialUnknown>`` entries given (an entry
  without them depends on everything, which is always correct), and checks
  that every Float64 variable has a unit with a definition;
* :func:`stamp_content_token`, the build's last change of the archive, sets a
  content-derived instantiation token, so that the same sources give the same
  token and any change gives another one.

Standard library only.
"""

from __future__ import annotations

import uuid
from xml.etree import ElementTree as ET

from .annotate import AnnotationError, content_uuid, set_root_attribute
from .archive import MODEL_DESCRIPTION

# Fixed namespace of this project's FMI 3 instantiation tokens (uuid5 needs one).
_TOKEN_NAMESPACE = uuid.UUID("7c2d9e41-3b6a-5f08-a1d4-6e9b0c3f2a57")
_VOLATILE = ("instantiationToken", "generationDateAndTime")


def complete_fmi3_model_description(
    xml: bytes,
    dependencies: dict[str, list[str]],
    initial_dependencies: dict[str, list[str]],
    token: str | None = None,
) -> bytes:
    """Return ``xml`` with ModelStructure dependencies and ``token``.

    Parameters
    ----------
    xml : bytes
        modelDescription.xml as written by pythonfmu3.
    dependencies : dict
        For every output and continuous-state derivative (by name), the
        names of the states and inputs it depends on.
    initial_dependencies : dict
        For initial unknowns (by name), what their initial value depends on;
        an initial unknown not given keeps no ``dependencies`` (everything).
    token : str, optional
        New instantiation token; the one in ``xml`` is kept when None.

    Raises
    ------
    AnnotationError
        If a Float64 variable lacks a unit or its definition, an output or
        derivative lacks its dependencies, or a dependency names no variable.
    """
    root = ET.fromstring(xml)
    if root.get("fmiVersion") != "3.0":
        raise AnnotationError(
            f"not an FMI 3.0 modelDescription: fmiVersion {root.get('fmiVersion')!r}"
        )
    if token is not None:
        root.set("instantiationToken", token)
    defined = {u.get("name") for u in root.iterfind("UnitDefinitions/Unit")}
    vr_of, name_of = {}, {}
    for var in root.find("ModelVariables"):
        name, vr = var.get("name"), var.get("valueReference")
        vr_of[name], name_of[vr] = vr, name
        if var.tag == "Float64":
            unit = var.get("unit")
            if unit is None:
                raise AnnotationError(f"Float64 variable {name!r} has no unit")
            if unit not in defined:
                raise AnnotationError(f"unit {unit!r} of {name!r} has no definition")

    def vrs(names, owner):
        missing = [n for n in names if n not in vr_of]
        if missing:
            raise AnnotationError(f"{owner!r} depends on unknown variables {missing}")
        return " ".join(sorted((vr_of[n] for n in names), key=int))

    structure = root.find("ModelStructure")
    for unknown in structure:
        name = name_of[unknown.get("valueReference")]
        if unknown.tag in ("Output", "ContinuousStateDerivative"):
            if name not in dependencies:
                raise AnnotationError(f"no dependencies given for the {unknown.tag} {name!r}")
            unknown.set("dependencies", vrs(dependencies[name], name))
        elif unknown.tag == "InitialUnknown" and name in initial_dependencies:
            unknown.set("dependencies", vrs(initial_dependencies[name], name))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def content_token(members: dict[str, bytes]) -> str:
    """A token derived from every member of an FMU but the build-varying attributes."""
    return content_uuid(members, _TOKEN_NAMESPACE, _VOLATILE)


def stamp_content_token(members: dict[str, bytes]) -> dict[str, bytes]:
    """The archive with its instantiation token set to :func:`content_token`.

    The build's last change of the archive, so that the token covers the
    final content.
    """
    return {
        **members,
        MODEL_DESCRIPTION: set_root_attribute(
            members[MODEL_DESCRIPTION], "instantiationToken", content_token(members)
        ),
    }
