"""Units of the project's FMU variables, with their SI base-unit exponents.

Standard library only (embedded in the FMUs).

Unit names follow the FMI convention of the variables' ``unit`` attribute;
the exponents go into the modelDescription's ``<UnitDefinitions>`` as
``<BaseUnit>`` attributes (FMI 2.0 Sec. 2.2.2).
"""

UNIT_DEFINITIONS = {
    "1": {},
    "s": {"s": 1},
    "1/s2": {"s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
}
