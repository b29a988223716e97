"""The studies run with the master: metrics, the Fig. 3 comparison, sweeps on Dask, the report.

May import the master (``cosim``), controllers, furuta_model, the scientific stack; never fmpy.

The FMU is reached through the master's :mod:`cosim.plant`; the master imports
the studies only from its CLI.
"""
