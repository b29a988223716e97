"""The studies run with the master: metrics, the Fig. 3 comparison, sweeps on Dask, the report.

May import the master (``cosim`` outside this package), ``controllers``, ``furuta_model``
and the scientific stack; never fmpy (the FMU is reached through :mod:`cosim.plant`).
"""
