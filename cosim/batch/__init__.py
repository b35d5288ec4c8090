"""Batch runs: scenarios, sweeps and sensitivity on dask.distributed.

Bottom to top: ``options`` (:class:`~cosim.batch.options.BatchOptions`, how a batch runs),
``scenarios`` (a scenario, its row, the checks before any run), ``journal`` (rows on disk as
they come), ``table`` (the typed result table), ``cluster`` (dask.distributed), ``runner``
(the engine), ``sweep`` and ``sensitivity`` (the studies), ``plots``, ``report`` (what the
commands print). The modules import from :mod:`cosim.study` and the layers below it, never
from :mod:`cosim.identify` or the CLI.

The optional extras (the ``sweep`` extra: dask, distributed, pandas, SALib, tqdm; pyarrow of
``parquet``) are imported inside the functions that use them (``# lazy: optional extra``):
``hmcvt --help`` imports ``sweep`` and ``sensitivity`` for their choices, and every command
but ``sweep`` and ``sensitivity`` runs without the extras. Only ``cluster`` imports its
extras at the top (its plugin subclasses ``distributed.WorkerPlugin``); ``runner`` imports it
after :func:`~cosim.batch.options.require_extra` has checked them, so a missing extra is
the one-line "this needs the sweep extra" error, never a traceback.
"""
