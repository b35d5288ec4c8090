"""Scenarios on dask.distributed: a local cluster or an existing one, FMUs shipped to workers.

The one module of the package that needs the sweep extra to be imported (its plugin is a
``distributed.WorkerPlugin``); :func:`cosim.batch.runner.run_scenarios` imports it once
:func:`cosim.batch.options.require_extra` has found the extra.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import sys
import threading
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from multiprocessing import resource_tracker
from pathlib import Path
from typing import TYPE_CHECKING, Any

import dask
from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker
from distributed.scheduler import KilledWorker
from tqdm import tqdm

from cosim.batch.options import BatchOptions, worker_count
from cosim.batch.scenarios import Scenario, failed_row, scenario_row
from cosim.engine.pool import InstancePool
from cosim.errors import ConfigurationError, CosimError
from cosim.interrupt import held
from cosim.study.settings import StudySettings

if TYPE_CHECKING:
    from distributed import Future, Worker

__all__ = ["WORKER_CONFIG", "FmuFiles", "execute", "local_cluster"]


class FmuFiles(WorkerPlugin):
    """The study's FMU files, shipped to every worker of the cluster (also later ones).

    Dask sends the plugin, FMU bytes included (about 2.6 MB for the three), to each worker
    when it is registered and to each worker that joins later; :meth:`setup` writes the
    files into the worker's local directory. Each thread of a worker runs its scenarios on
    its own :class:`cosim.engine.pool.InstancePool`, so the FMUs are extracted and instantiated
    once per worker thread. :func:`execute` unregisters the plugin when the study ends:
    :meth:`teardown` frees the instances and deletes the files.

    Parameters
    ----------
    fmus : mapping of str to Path
        FMU file by model identifier (:func:`cosim.study.locate.find_fmus`).
    """

    def __init__(self, fmus: Mapping[str, Path]) -> None:
        self.files = {model: Path(path).read_bytes() for model, path in fmus.items()}
        digest = hashlib.sha256()
        for model in sorted(self.files):
            digest.update(model.encode() + hashlib.sha256(self.files[model]).digest())
        self.name = f"hmcvt-fmus-{digest.hexdigest()[:12]}-{uuid.uuid4().hex[:8]}"
        """Plugin name: the FMUs' digest and a token of this study (studies never share)."""
        self.paths: dict[str, Path] = {}

    def setup(self, worker: Worker) -> None:
        """Write the FMU files into the worker's local directory."""
        self.folder = Path(worker.local_directory) / self.name
        self.folder.mkdir(parents=True, exist_ok=True)
        for model, data in self.files.items():
            path = self.folder / f"{model}.fmu"
            partial = path.with_name(path.name + ".partial")
            partial.write_bytes(data)
            os.replace(partial, path)
            self.paths[model] = path
        self.files = {}
        self._lock = threading.Lock()
        self._pools: dict[int, InstancePool] = {}
        self._on_loan = 0
        self._closed = False

    @contextmanager
    def lease(self, reuse: bool) -> Iterator[InstancePool | None]:
        """Lend the calling thread's instance pool (None without ``reuse``) for one run.

        A scenario that Dask cancelled keeps running in its thread until it returns; a
        :meth:`teardown` meanwhile leaves the instances and files to the last run on loan,
        which frees them when it ends.
        """
        with self._lock:
            if self._closed:
                raise CosimError(f"the FMUs of {self.name} were removed from this worker")
            pool = self._pools.setdefault(threading.get_ident(), InstancePool())
            self._on_loan += 1
        try:
            yield pool if reuse else None
        finally:
            with self._lock:
                self._on_loan -= 1
                last = self._closed and self._on_loan == 0
            if last:
                self._free()

    def teardown(self, worker: Worker) -> None:
        """Free the instances and delete the files, now or when the last run ends."""
        with self._lock:
            self._closed = True
            idle = self._on_loan == 0
        if idle:
            self._free()

    def _free(self) -> None:
        for pool in self._pools.values():
            pool.close()
        shutil.rmtree(self.folder, ignore_errors=True)


def _run_on_worker(
    scenario: Scenario, settings: StudySettings, plugin: str, reuse: bool
) -> dict[str, Any]:
    """Run one scenario on this worker with its shipped FMUs (the task of each scenario)."""
    files = get_worker().plugins[plugin]
    with files.lease(reuse) as pool:
        return scenario_row(scenario, settings, files.paths, pool)


@contextmanager
def _connect(workers: int | None, scheduler: str | None) -> Iterator[Client]:
    """Yield a client of an existing scheduler, or of a new local cluster (shut after)."""
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            problem = f"cannot reach the Dask scheduler {scheduler}: {err}"
            raise ConfigurationError([problem]) from err
        with client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of the local workers: no statistical profiler (a stack sample every 10 ms)
and fewer periodic checks. Each wake-up of a worker's event loop takes the GIL from the
thread that runs the FMUs; with Dask's defaults a 30 s start costs a worker about 15 % more
CPU time (BENCHMARKS.md). docs/sweep.md gives the same settings for remote workers."""


def local_cluster(workers: int | None = None) -> LocalCluster:
    """Return a new local cluster of worker processes for scenarios.

    One thread per worker (the FMUs run Python: one scenario per process at a time),
    :data:`WORKER_CONFIG`, the dashboard on a free port, and workers that never get the
    terminal's Ctrl-C (this process handles it). Ctrl-C during the start-up is held
    (:func:`cosim.interrupt.held`, which the workers inherit as a blocked SIGINT) and
    raised once the cluster is up, after closing it.

    Parameters
    ----------
    workers : int or None
        Worker processes; None: one per CPU (:func:`worker_count`).
    """
    resource_tracker.ensure_running()  # started later, it would unblock SIGINT in its thread
    cluster = None
    try:
        with held(), dask.config.set(WORKER_CONFIG):
            cluster = LocalCluster(
                n_workers=worker_count(workers),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: other clusters may hold 8787
                silence_logs=logging.ERROR,
            )
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    return cluster


def _row(future: Future, scenario: Scenario, settings: StudySettings) -> dict[str, Any]:
    """Return a finished task's row; a task that Dask gave up on becomes an error row."""
    try:
        return future.result()
    except KilledWorker as err:
        return failed_row(
            scenario,
            settings,
            f"KilledWorker: every worker that ran this scenario died ({err}); an FMU may "
            "crash the process: run it alone with cosim.study.runs.run_start",
        )
    except Exception as err:  # a task that could not run is a failed scenario, not a stop
        return failed_row(scenario, settings, f"{type(err).__name__}: {err}")


def execute(
    scenarios: Sequence[Scenario],
    settings: StudySettings,
    fmus: Mapping[str, Path],
    *,
    on_row: Callable[[dict[str, Any]], None],
    options: BatchOptions,
) -> int:
    """Run scenarios on Dask; hand each row to ``on_row`` as its run ends.

    Parameters
    ----------
    scenarios : sequence of Scenario
    settings : StudySettings
    fmus : mapping of str to Path
        FMU by model identifier; shipped to the workers (:class:`FmuFiles`).
    on_row : callable
        Called in this process with each row (:func:`cosim.batch.scenarios.scenario_row`), in
        the order the runs end.
    options : BatchOptions
        Its ``workers`` (a new local cluster) or ``scheduler`` (an existing one), ``progress``
        (a tqdm bar on stderr: runs done, failed, rate and time left) and ``reuse`` (each
        worker thread's :class:`InstancePool`; False loads the FMUs per run).

    Returns
    -------
    int
        Workers of the cluster when the runs were submitted.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, after the pending runs are cancelled and the cluster is shut down.
    """
    with _connect(options.workers, options.scheduler) as client:
        plugin = FmuFiles(fmus)
        client.register_plugin(plugin)
        size = len(client.nthreads())
        token = plugin.name.rpartition("-")[2]
        futures = client.map(
            _run_on_worker,
            scenarios,
            settings=settings,
            plugin=plugin.name,
            reuse=options.reuse,
            key=[f"hmcvt-{token}-scenario-{s.index}" for s in scenarios],
        )
        by_key = {f.key: s for f, s in zip(futures, scenarios, strict=True)}
        failed = 0
        bar = tqdm(
            total=len(scenarios),
            unit="run",
            desc=f"{size} workers",
            disable=not options.progress,
            file=sys.stderr,
            dynamic_ncols=True,
        )
        try:
            for future in as_completed(futures):
                row = _row(future, by_key[future.key], settings)
                on_row(row)
                failed += bool(row["error"])
                bar.set_postfix_str(f"failed {failed}", refresh=False)
                bar.update()
        except BaseException:
            client.cancel(futures)
            if options.scheduler is None:
                _quiet_shutdown(client)
            raise
        finally:
            bar.close()
            _unregister(client, plugin.name)
    return size


def _quiet_shutdown(client: Client) -> None:
    """Silence Dask's log of a local cluster closed while its workers still run.

    After Ctrl-C the scenarios that Dask cancelled keep their worker threads busy until
    they return, and the closing workers and scheduler log every heartbeat and broadcast
    cut short on the way (tracebacks of ``CommClosedError``). Which runs finished is
    already written; those messages say nothing to the user.
    """

    def quiet() -> None:
        for name in ("distributed", "asyncio", "tornado"):
            logging.getLogger(name).setLevel(logging.CRITICAL)

    quiet()
    try:
        client.run(quiet)
    except Exception as err:  # a worker lost on the way: it logs nothing more either
        logging.getLogger(__name__).info("could not quiet the workers: %s", err)


def _unregister(client: Client, name: str) -> None:
    """Remove the study's plugin from the workers: their instances are freed, files deleted."""
    try:
        client.unregister_worker_plugin(name)
    except Exception as err:  # a lost scheduler: nothing left to clean up there
        logging.getLogger(__name__).info("could not unregister %s: %s", name, err)
