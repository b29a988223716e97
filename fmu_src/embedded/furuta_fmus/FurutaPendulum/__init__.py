"""The damped Furuta pendulum FMU: its variable table and what its FMI calls do.

May import the standard library, :mod:`furuta_fmi` and :mod:`furuta_model`.
"""

from .variables import TABLE, start_values

__all__ = ["TABLE", "start_values"]
