"""Dask worker plugin of :mod:`cosim.sweep`: frees the worker's FMU instances at shutdown.

A module of its own so that :mod:`cosim.sweep` (and with it the CLI) does not
import :mod:`distributed` unless a Dask cluster is used.
"""

from __future__ import annotations

from distributed import WorkerPlugin

from . import release_plants


class FmuCachePlugin(WorkerPlugin):
    """Free the FMU instances cached by :func:`cosim.sweep.cached_plant` when the worker closes."""

    name = "furuta-fmu-cache"

    def teardown(self, worker) -> None:
        release_plants()
