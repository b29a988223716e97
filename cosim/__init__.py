"""Co-simulation master of the Furuta pendulum FMU and the SMC+ANN controllers.

Only this package imports fmpy (the masters through :mod:`cosim.fmu`).
"""
