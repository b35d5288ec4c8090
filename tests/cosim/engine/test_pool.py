"""Instances reused across runs (fmi2Reset) give the runs of fresh instances, bit for bit."""

import numpy as np
import pytest

from cosim.engine.instance import FmuInstance
from cosim.engine.master import Master
from cosim.engine.pool import InstancePool
from cosim.errors import ConfigurationError, CosimError, CosimStepError
from cosim.study.runs import run_start, scenario_system
from cosim.study.settings import StudySettings

pytestmark = pytest.mark.integration

SHORT = StudySettings(stop_time_s=2.0)
STALL = {"plant.engine_accessory_torque": 600.0}  # the engine stalls at t = 1.29 s
FAIL = {"plant.numerics_max_communication_step": 0.001}  # below the step: every step refused
RUNS = (
    (0.75, STALL),
    (0.5, FAIL),
    (0.5, {}),
    (0.75, {"controller.control_sample_period": 0.06}),  # another controller step
    (0.3, {"plant.vehicle_mass": 7000.0}),
)


def _outcome(fmus, pedal, overrides, pool):
    try:
        return run_start(fmus, pedal, SHORT, overrides=overrides, pool=pool).recording
    except CosimStepError as err:
        return str(err)


def test_pool_runs_equal_fresh_runs_bit_for_bit(built_fmus):
    with InstancePool() as pool:
        for pedal, overrides in RUNS:
            fresh = _outcome(built_fmus, pedal, overrides, None)
            reused = _outcome(built_fmus, pedal, overrides, pool)
            if isinstance(fresh, str):
                assert "exceeds numerics_max_communication_step" in fresh
                assert reused == fresh
                continue
            assert reused.dtype == fresh.dtype
            for name in fresh.dtype.names:
                assert reused[name].tobytes() == fresh[name].tobytes(), name
        assert pool.loads == 3  # each FMU extracted and instantiated once
        assert pool.resets == 3 * (len(RUNS) - 1)


def test_pool_stalled_run_ends_at_the_stall_with_the_metrics_up_to_it(built_fmus):
    with InstancePool() as pool:
        result = run_start(built_fmus, 0.75, SHORT, overrides=STALL, pool=pool)
    assert result.metrics.stalled and result.metrics.stall_time_s == pytest.approx(1.29, abs=0.01)
    t = result.recording["time"]  # to the last whole step; the plant located the stall in the next
    assert t[-1] < result.metrics.stall_time_s <= t[-1] + (t[1] - t[0])
    assert not result.metrics.start_complete
    stall_speed = 450.0 * 2 * np.pi / 60  # engine_stall_speed [rad/s]
    assert result.recording["plant.engine_speed"][-1] < 1.1 * stall_speed


def test_pool_reports_the_failing_run_with_only_its_own_log(built_fmus):
    with InstancePool() as pool:
        _outcome(built_fmus, 0.75, FAIL, pool)
        message = _outcome(built_fmus, 0.75, FAIL, pool)
    assert message.count("exceeds numerics_max_communication_step") == 1


def test_pool_refuses_to_run_after_close(built_fmus):
    pool = InstancePool()
    pool.close()
    with pytest.raises(CosimError, match="closed"):
        run_start(built_fmus, 0.5, SHORT, pool=pool)


def test_master_with_given_instances_runs_only_loaded(built_fmus):
    system = scenario_system(built_fmus, 0.5, SHORT)
    instances = {c.name: FmuInstance.open(c.name, c.fmu) for c in system.components}
    master = Master(system, instances=instances)
    with pytest.raises(ConfigurationError, match="run_loaded"):
        master.run()
    with pytest.raises(ConfigurationError, match="instances given"):
        Master(system, instances={k: v for k, v in instances.items() if k != "plant"})
    assert np.all(np.diff(Master(system).run()["time"]) > 0)
