"""A Dask ``LocalCluster`` set up for folder runs: single-threaded workers that watch themselves less.

A Dask worker samples its running task's stack every 10 ms (for the
dashboard's profile), checks its event loop every 20 ms, its memory every
100 ms and the system every 500 ms. Beside a detection that holds the
interpreter for tens of milliseconds, that monitoring took about a fifth more
CPU time per image than a ``--jobs`` worker needed, and a LocalCluster's
scheduler runs in this very process, on the same cores. :data:`QUIET_MONITORS`
turns the profiler off and the other intervals down; a worker's memory is
still checked every second, which is plenty when each worker holds about one
image. ``visionfit batch --dask local`` runs on :func:`local_client`.
"""

from __future__ import annotations

import copy
from contextlib import contextmanager

from ..errors import VisionfitError
from .executors import default_jobs

#: Dask settings for the workers of :func:`local_client` (the same keys set a cluster of one's own).
QUIET_MONITORS = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


@contextmanager
def local_client(workers: int | None = None, **cluster_options):
    """A ``distributed.Client`` on a new LocalCluster of ``workers`` single-threaded processes.

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: one per core).
    **cluster_options
        More keyword arguments of ``distributed.LocalCluster`` (``memory_limit=``, ...).

    Yields
    ------
    distributed.Client
        Closed, with its cluster, on leaving the block.

    Raises
    ------
    VisionfitError
        When Dask is not installed.

    Examples
    --------
    >>> from visionfit.batch import local_client, run
    >>> with local_client(2) as client:                       # doctest: +SKIP
    ...     report = run("plates/", "results/", client=client)
    """
    distributed = import_distributed()
    import dask

    options = {"threads_per_worker": 1, "processes": True, "dashboard_address": ":0", **cluster_options}
    with dask.config.set(QUIET_MONITORS):
        # A copy for the nannies: they would otherwise share the settings undone on leaving this block,
        # and a worker restarted after a crash would profile again.
        options.setdefault("config", {"distributed": copy.deepcopy(dask.config.get("distributed"))})
        # ":0" puts the scheduler's web page on a free port (None would still take 8787, and clash)
        cluster = distributed.LocalCluster(n_workers=workers or default_jobs(), **options)
    with cluster, distributed.Client(cluster) as client:
        yield client


def import_distributed():
    """The ``distributed`` module, or a VisionfitError that says how to install it."""
    try:
        import distributed
    except ImportError:
        raise VisionfitError("running on Dask needs Dask: install visionfit[dask] (dask and distributed)") from None
    return distributed
