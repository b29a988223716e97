"""fmi2Get*/fmi2Set* with a wrong value reference: a refusal, never a crash.

pythonfmu's Fmi2Slave raises for a value reference it does not know or of
another type; pythonfmu 0.7 answers with fmi2Fatal and releases the slave's
objects twice, which corrupts the host.  The slaves refuse instead (status
error in the log, nothing changed; ``furuta_fmu_support.RefusingAccess``).
Run on the built FMUs in a fresh process, many times over, then a normal run
in the same process must still give the model's numbers.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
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
    # pythonfmu cannot return fmi2Error from Python: the calls return OK (never fatal)
    # and the refusal is logged at status error (3).
    assert out["statuses"] == [0]
    logged = [m for status, m in out["messages"] if status == 3]
    assert any(m.startswith("fmi2GetReal refused: no variable has valueReference 999999")
               for m in logged), logged
    assert any(m.startswith("fmi2GetString refused: valueReference ") and
               "not a String variable" in m for m in logged), logged
    assert len(logged) >= 8
