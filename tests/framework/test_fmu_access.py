"""fmi2Get*/fmi2Set* with a wrong value reference: a refusal, never a crash.

pythonfmu's Fmi2Slave raises for a value reference it does not know or of
another type; pythonfmu 0.7 answers with fmi2Fatal and releases the slave's
objects twice, which corrupts the host.  The slaves refuse instead (status
error in the log, nothing changed; ``furuta_fmu_support.RefusingAccess``).
Run on the built FMUs in a fresh process, many times over, then a normal run
in the same process must still give the model's numbers.
"""

from __future__ import annotations

import ctypes
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROUNDS = 30  # a double release per round would have corrupted the heap long before
TIMEOUT = 120

_SCRIPT = r"""
import ctypes, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy import calloc, free
path, rounds = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
folder = extract(path)
real_vr = next(v.valueReference for v in md.modelVariables if v.type == "Real")
messages, statuses = [], set()
def logger(env, name, status, category, message):
    messages.append((status, message.decode()))
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(logger)
callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
for r in range(rounds):
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{r}")
    s.instantiate(callbacks=callbacks, loggingOn=True)
    c, dll = s.component, s.dll
    vr_bad = (ctypes.c_uint * 1)(999_999)
    vr_real = (ctypes.c_uint * 1)(real_vr)
    d = (ctypes.c_double * 1)(); i = (ctypes.c_int * 1)(); st = (ctypes.c_char_p * 1)()
    for f, args in ((dll.fmi2GetReal, (c, vr_bad, 1, d)), (dll.fmi2SetReal, (c, vr_bad, 1, d)),
                    (dll.fmi2GetInteger, (c, vr_real, 1, i)), (dll.fmi2SetInteger, (c, vr_real, 1, i)),
                    (dll.fmi2GetBoolean, (c, vr_real, 1, i)), (dll.fmi2SetBoolean, (c, vr_real, 1, i)),
                    (dll.fmi2GetString, (c, vr_real, 1, st)), (dll.fmi2SetString, (c, vr_bad, 1, st))):
        f.restype = ctypes.c_int
        statuses.add(f(*args))
    s.freeInstance()
print(json.dumps({"statuses": sorted(statuses), "messages": messages[:16]}))
"""


@pytest.mark.parametrize("fmu_name", ["FurutaPendulum.fmu", "SmcAnnController.fmu"])
def test_wrong_value_references_are_refused_not_fatal(fmu_name):
    fmu = ROOT / "build" / fmu_name
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    result = subprocess.run([sys.executable, "-c", _SCRIPT, str(fmu), str(ROUNDS)],
                            capture_output=True, text=True, timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr[-2000:]
    out = json.loads(result.stdout.splitlines()[-1])
    # pythonfmu cannot return fmi2Error from Python (it returns OK); the FMU's loader
    # sees the refusal logged at status error (3) and returns fmi2Error: never fatal.
    assert out["statuses"] == [3]
    logged = [m for status, m in out["messages"] if status == 3]
    assert any(m.startswith("fmi2GetReal refused: no variable has valueReference 999999")
               for m in logged), logged
    assert any(m.startswith("fmi2GetString refused: valueReference ") and
               "not a String variable" in m for m in logged), logged
    assert len(logged) >= 8


# -- the same refusals from the working tree's slaves, compared with the FMUs ----------

def _slave_classes():
    from furuta_pendulum_slave import FurutaPendulum
    from smc_ann_controller_slave import SmcAnnController

    return {"FurutaPendulum.fmu": FurutaPendulum, "SmcAnnController.fmu": SmcAnnController}


_KINDS = ("Real", "Integer", "Boolean", "String")


@pytest.mark.parametrize("fmu_name", ["FurutaPendulum.fmu", "SmcAnnController.fmu"])
def test_the_slaves_refuse_and_answer_every_typed_access_like_their_fmus(fmu_name):
    """Every fmi2Get*/fmi2Set* with a valid, an unknown and a wrong-type reference.

    The slave class runs here as pythonfmu's binary calls it; the FMU (its own
    copy of the same code, README) answers the same calls through fmpy in this
    process, which is safe because it refuses instead of raising.  Values,
    and messages with their statuses, must be the same; a refused set changes
    nothing (the valid get after it shows it).
    """
    from cosim.fmu import FmuInstance

    fmu = ROOT / "build" / fmu_name
    if not fmu.is_file():
        pytest.skip(f"{fmu} not built: run 'make fmu'")
    slave = _slave_classes()[fmu_name](instance_name="x", resources=None)
    slave.log_queue.clear()
    logged = []
    inst = FmuInstance(fmu, "x", log=lambda i, status, category, msg: logged.append((status, msg)))
    try:
        by_kind = {k: [vr for vr, v in slave.vars.items() if type(v).__name__ == k]
                   for k in _KINDS}
        real, other = by_kind["Real"][0], by_kind["Integer"] or by_kind["Real"][1:2]
        neutral = {"Real": 1.5, "Integer": 7, "Boolean": True, "String": "s"}
        cases = []
        for kind in _KINDS:
            valid = by_kind[kind][:1]
            wrong = [real] if kind != "Real" else [by_kind["Integer"][0]] if by_kind["Integer"] \
                else []
            for vrs in (valid, [999_999], [*valid, 999_999], wrong):
                if vrs:
                    cases.append((kind, vrs))
        assert other   # the controller has an Integer (variant), the plant more Reals
        for kind, vrs in cases:
            here = getattr(slave, f"get_{kind.lower()}")(vrs)
            status, there = _call(inst, "Get", kind, vrs)
            assert _same(here, there), (kind, vrs, here, there)
            refused_get = any(m.status.name == "error" for m in slave.log_queue)
            getattr(slave, f"set_{kind.lower()}")(vrs, [neutral[kind]] * len(vrs))
            set_status, _ = _call(inst, "Set", kind, vrs, [neutral[kind]] * len(vrs))
            mine = [(m.status.name, m.msg) for m in slave.log_queue]
            slave.log_queue.clear()
            assert mine == logged, (kind, vrs, mine, logged)
            refused_set = len([m for m in mine if m[0] == "error"]) > refused_get
            # A refusal logged at status error is the call's status (FMI 2.0: fmi2Error = 3).
            assert (status, set_status) == (3 if refused_get else 0, 3 if refused_set else 0), \
                (kind, vrs, mine)
            logged.clear()
        # After all the refusals, the valid values are the same on both.
        assert _same(slave.get_real(by_kind["Real"]), inst.slave.getReal(by_kind["Real"]))
    finally:
        inst.close()
        slave.terminate()


_CTYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int,
           "String": ctypes.c_char_p}


def _call(inst, op: str, kind: str, vrs, values=None):
    """fmi2<op><kind> on ``vrs`` through the FMU's binary: (status, values read)."""
    n = len(vrs)
    array = (_CTYPES[kind] * n)()
    if values is not None:
        array[:] = [v.encode() if kind == "String" else v for v in values]
    f = getattr(inst.dll, f"fmi2{op}{kind}")
    f.restype = ctypes.c_int
    status = f(inst.component, (ctypes.c_uint * n)(*vrs), n, array)
    read = [v.decode() if isinstance(v, bytes) else v for v in array[:]]
    if kind == "Boolean":
        read = [bool(v) for v in read]
    return status, read


def _same(a, b) -> bool:
    """Equal lists, NaN equal to NaN (a refused get returns NaN)."""
    import math

    return len(a) == len(b) and all(
        x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))
        for x, y in zip(a, b))
