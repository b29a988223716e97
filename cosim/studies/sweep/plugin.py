"""Dask worker plugin of the sweeps: frees the worker's FMU instances at shutdown.

A module of its own, imported only when a Dask executor starts, so that the
package (and with it the CLI) does not import :mod:`distributed` unless a Dask
cluster is used.
"""

from __future__ import annotations

from distributed import WorkerPlugin

from .cache import release_plants


class FmuCachePlugin(WorkerPlugin):
    """Free the FMU instances cached by :func:`~cosim.studies.sweep.cache.cached_plant`.

    Called when the worker closes.
    """

    name = "furuta-fmu-cache"

    def teardown(self, worker) -> None:
        release_plants()
