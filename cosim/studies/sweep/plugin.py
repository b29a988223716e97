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


class ScipyPreloadPlugin(WorkerPlugin):
    """Import scipy.linalg on the worker's main thread before a run needs it.

    A process that imports scipy.linalg on a thread *after* creating a
    pythonfmu FMU instance on that thread corrupts its heap by the time it
    exits (seen here: ``free(): corrupted unsorted chunks`` at the shutdown of
    every worker that had run lqr; reproduced without Dask by an FMU instance
    and ``import scipy.linalg`` on one thread; an import before the instance,
    or on another thread, is harmless).  The LQR design imports scipy on the
    worker's executor thread, where the FMU instance lives, so the sweeps
    with a controller other than the SMC variants import it here first.
    """

    name = "furuta-scipy-preload"

    def setup(self, worker) -> None:
        import scipy.linalg  # noqa: F401
