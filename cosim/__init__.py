"""Co-simulation master of the Furuta pendulum FMU and the SMC+ANN controllers, and the CLI.

May import fmpy (the masters through :mod:`cosim.fmu`), controllers, furuta_model, numpy, pandas,
and scipy (only inside the LQR design of :mod:`cosim.lqr`).

The studies run with the master (metrics, comparison, sweeps, report) are the
subpackage :mod:`cosim.studies`; besides ``fmu_src.packaging``, only this
package imports fmpy.  ``cosim.crosscheck`` only forwards the old spelling of
:mod:`fmu_src.packaging.crosscheck`.
"""
