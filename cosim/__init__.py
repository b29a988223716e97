"""Co-simulation master of the Furuta pendulum FMU and its controllers, the CLI and the Python API.

May import fmpy (the masters through :mod:`cosim.fmu`), controllers, furuta_model, numpy, pandas,
the FMI framework's names (:mod:`furuta_fmi.variables`) and scipy (only inside the fit of
:mod:`cosim.identification.fit`; the LQR's design, :mod:`controllers.lqr`, imports it too).

The studies run with the master (metrics, comparison, sweeps, report) are the
subpackage :mod:`cosim.studies`; besides ``fmu_src.packaging``, only this
package imports fmpy.

The Python API is at package level (:mod:`cosim.api`), imported on first use
so that ``import cosim`` stays cheap::

    import cosim
    scenario = cosim.make_scenario("demo", controller="lqr", theta2_0=0.3)
    result = cosim.simulate(scenario)          # result.frame, .diverged_at, .reason
    cosim.compute_metrics(result.frame)
    rows = cosim.sweep(["lambda_u=1:4:7"], controllers="smc-sat,smc-ann")
    fit = cosim.identify("recording.csv", fix={"m2": 0.035})   # see cosim.identification
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_API = {
    "make_scenario": "cosim.config",
    "Scenario": "cosim.config",
    "ScenarioError": "cosim.config",
    "simulate": "cosim.api",
    "sweep": "cosim.api",
    "FmuNotBuiltError": "cosim.plant",
    "RunResult": "cosim.run_rules",
    "compute_metrics": "cosim.studies.metrics",
    "identify": "cosim.identification",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    value = importlib.import_module(module)
    value = getattr(value, name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))
