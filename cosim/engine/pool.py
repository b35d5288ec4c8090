"""FMU instances kept loaded across runs: instantiated once, reset between runs."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import numpy as np

from cosim.engine.instance import FmuInstance
from cosim.engine.master import Master
from cosim.engine.observers import StopWhen
from cosim.engine.system import System
from cosim.errors import CosimError

__all__ = ["InstancePool"]


class InstancePool:
    """Run systems of the same FMUs one after the other on instances kept loaded.

    The first run of a component instantiates its FMU (extracted once per process,
    :func:`cosim.engine.instance.extracted`); every later run of
    a component of the same name and FMU file resets the instance (``fmi2Reset``) and sets
    it up again (``fmi2SetupExperiment``, the parameters, initialization), instead of
    extracting and instantiating anew (:func:`cosim.engine.master.simulate`). The FMUs of this
    project rebuild their simulation object on reset, so a run on a reused instance is bit
    for bit the run of a fresh one (``tests/cosim/engine/test_pool.py``). An instance whose run
    failed is reset as well; one that reported ``fmi2Fatal`` or whose reset failed is
    dropped and loaded again when next needed.

    Not thread-safe: use one pool per thread. Use it as a context manager, or call
    :meth:`close`, to free the instances.

    Attributes
    ----------
    loads : int
        Instances loaded (instantiated) so far.
    resets : int
        Instances reset for reuse so far.
    """

    def __init__(self) -> None:
        self._open = True
        self._instances: dict[str, FmuInstance] = {}
        self._used: set[str] = set()
        self.loads = 0
        self.resets = 0

    def simulate(
        self,
        system: System,
        *,
        algorithm: str = "gauss-seidel",
        record: Sequence[str] | None = None,
        until: StopWhen | None = None,
    ) -> np.ndarray:
        """Run ``system`` on the pool's instances; as :func:`cosim.engine.master.simulate`.

        Parameters
        ----------
        system : System
        algorithm : {"gauss-seidel", "jacobi"}
        record : sequence of str or None
            Variables as ``instance.variable``; None records every output.
        until : StopWhen or None
            Ends the run at the first point where its test holds.

        Returns
        -------
        numpy.ndarray
            Structured array, ``time`` [s] first.
        """
        if not self._open:
            raise CosimError("the instance pool is closed")
        system.check()
        start_s = system.experiment.start_time_s
        instances = {}
        for comp in system.components:
            instances[comp.name] = self._ready(comp.name, Path(comp.fmu), start_s)
        master = Master(system, algorithm=algorithm, record=record, instances=instances)
        self._used.update(instances)
        return master.run_loaded(until=until)

    def _ready(self, name: str, fmu: Path, start_s: float) -> FmuInstance:
        """Return the instance of component ``name``: loaded, or reset after a run."""
        inst = self._instances.get(name)
        if inst is not None and (inst.fmu_path != fmu or inst.fatal):
            self._drop(name)
            inst = None
        if inst is not None and name in self._used:
            try:
                inst.reset(start_s)
            except CosimError:
                self._drop(name)
                inst = None
            else:
                self._used.discard(name)
                self.resets += 1
        if inst is None:
            inst = FmuInstance.open(name, fmu)
            inst.load(start_s)
            self._instances[name] = inst
            self.loads += 1
        return inst

    def _drop(self, name: str) -> None:
        self._instances.pop(name).release()
        self._used.discard(name)

    def close(self) -> None:
        """Free every instance; the pool cannot run again."""
        for name in list(self._instances):
            self._drop(name)
        self._open = False

    def __enter__(self) -> InstancePool:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
