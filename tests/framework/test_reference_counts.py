"""pythonfmu 0.7's findClass takes a reference from the slave module's dict.

For every instance, pythonfmu executes the slave module's code again in the
module's dict and then calls Py_DECREF on that dict, a borrowed reference.
Uncompensated, each instance leaves the dict's count one short of the
references that exist; the dict is then freed while in use, and the host
dies with heap corruption (seen at the exit of Dask workers and of a process
that imported scipy on the thread that had instantiated the FMU).  The slaves
offset it (furuta_fmi.fmi2.offset_find_class_decref).

Oracle: the garbage collector's list of the objects that refer to the dict
(``gc.get_referrers``); the reference count may exceed it (one reference
taken at import on purpose, C-level references gc cannot see) but never fall
short of it.  Run in a fresh interpreter on the built FMUs, so that the code
under test is the FMUs'.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
N_INSTANCES = 20  # each uncompensated instance would leave the count one shorter
TIMEOUT = 120

_SCRIPT = r"""
import gc, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
folder = extract(path)
slaves = []
for i in range(int(sys.argv[2])):
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{i}")
    slave.instantiate()
    slaves.append(slave)
for slave in slaves:
    slave.freeInstance()
gc.collect()
name = open(f"{folder}/resources/slavemodule.txt").read().strip()
namespace = sys.modules[name].__dict__
count = sys.getrefcount(namespace) - 1  # minus the argument's own reference
print(json.dumps({"count": count, "referrers": len(gc.get_referrers(namespace))}))
"""


@pytest.mark.parametrize("fmu_name", ["FurutaPendulum.fmu", "SmcAnnController.fmu"])
def test_instances_leave_the_slave_module_its_references(fmu_name):
    fmu = ROOT / "build" / fmu_name
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    result = subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(fmu), str(N_INSTANCES)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout.splitlines()[-1])
    assert out["count"] >= out["referrers"], out
    # ... and not by more than the one reference taken at import plus those of the
    # module object and its imports' bindings, whatever the number of instances.
    assert out["count"] - out["referrers"] <= 2, out


def test_the_offset_adds_exactly_one_reference_to_the_dict_it_is_given():
    """The working tree's helper itself (the test above runs the FMUs' copies)."""
    from furuta_fmi.fmi2 import offset_find_class_decref

    namespace = {"x": 1}
    before = sys.getrefcount(namespace)
    offset_find_class_decref(namespace)
    offset_find_class_decref(namespace)
    assert sys.getrefcount(namespace) - before == 2
    # Give them back so that the dict is freed (a test must not leak on purpose).
    import ctypes

    ctypes.pythonapi.Py_DecRef(ctypes.py_object(namespace))
    ctypes.pythonapi.Py_DecRef(ctypes.py_object(namespace))
    assert sys.getrefcount(namespace) == before
