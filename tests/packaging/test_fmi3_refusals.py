"""FMI 3.0 functions that pythonfmu3 would answer by aborting the host.

pythonfmu3 0.3 implements the getters and setters of the types this FMU has
none of (Float32, Int8, ..., Binary, Clock), the clock and partition functions
and Scheduled Execution by throwing a C++ exception through the C interface:
std::terminate, the host aborts (seen: "terminate called after throwing an
instance of 'std::logic_error'", exit status 134).  The native loader answers
them itself with fmi3Error and a message to the instance's logger (NULL for
the instantiation).  Each is called here through the built FMU's binary, all
in one fresh process that must survive them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from fmu_src.packaging.native_loader import PYTHONFMU3_ABORTING

ROOT = Path(__file__).resolve().parents[2]
FMU3 = ROOT / "build" / "fmi3" / "FurutaPendulum.fmu"
FMI3_ERROR = 3
TIMEOUT = 120

# Calls every function named on argv with the instance and zero/NULL arguments
# (the loader does not look at them); prints each status and the messages logged.
_SCRIPT = r"""
import ctypes, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
path, names = sys.argv[1], sys.argv[2:]
md = read_model_description(path)
messages = []
def log(env, status, category, message):
    messages.append((status, message.decode()))
slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
slave.instantiate(logMessage=log)
slave.enterInitializationMode(); slave.exitInitializationMode()
statuses = {}
for name in names:
    if name == "fmi3InstantiateScheduledExecution":
        continue
    f = getattr(slave.dll, name)
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p] + [ctypes.c_void_p] * 5
    statuses[name] = f(slave.component, None, None, None, None, None)
se = slave.dll.fmi3InstantiateScheduledExecution
se.restype = ctypes.c_void_p
def scheduled_log(env, st, cat, msg):
    messages.append((st, msg.decode()))
callback = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                            ctypes.c_char_p)(scheduled_log)
se.argtypes = [ctypes.c_char_p] * 3 + [ctypes.c_bool] * 2 + [ctypes.c_void_p, type(callback)] + \
    [ctypes.c_void_p] * 3
instance = se(b"se", md.instantiationToken.encode(), b"", False, False, None, callback,
              None, None, None)
slave.terminate(); slave.freeInstance()
print(json.dumps({"statuses": statuses, "scheduled": instance, "messages": messages}))
"""


def test_aborting_functions_are_refused_with_a_message():
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    names = sorted(PYTHONFMU3_ABORTING)
    result = subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(FMU3), *names],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "terminate called" not in result.stderr
    out = json.loads(result.stdout.splitlines()[-1])
    assert out["statuses"] == {
        n: FMI3_ERROR for n in names if n != "fmi3InstantiateScheduledExecution"
    }
    assert out["scheduled"] is None
    logged = [m for status, m in out["messages"] if status == FMI3_ERROR]
    for name in names:
        assert f"{name} refused: {PYTHONFMU3_ABORTING[name]}" in logged, name
