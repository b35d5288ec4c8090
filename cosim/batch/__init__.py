"""Batch runs: scenarios, sweeps and sensitivity on dask.distributed."""
