"""The result files' columns as docs/usage/results.md ("The CSV") documents them: the tests' own copy.

Written out here, not imported from the project, so that a change of the
project's columns fails the tests that read a CSV.
"""

#: Columns of a run of an SMC variant: time, the plant's states, the torque, and
#: the controller's s, d_hat and kappa.
SMC_COLUMNS = ("time", "theta1", "theta2", "omega1", "omega2", "tau", "s", "d_hat", "kappa")
#: Columns of a run of a controller that logs nothing besides the torque (the LQR).
TORQUE_COLUMNS = SMC_COLUMNS[:6]
