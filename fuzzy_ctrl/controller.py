"""Sampled fuzzy start controller: pedal and engine speed to sigma_cmd."""

import math
from collections.abc import Mapping
from types import MappingProxyType

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.intention import PEDAL_RATE_RANGE, intention_fis, intention_table
from fuzzy_ctrl.params import ControllerParams
from fuzzy_ctrl.query_table import QueryTable, lookup, query_table
from fuzzy_ctrl.rate import DEVIATION_RANGE, INTENTION_RANGE, rate_fis
from fuzzy_ctrl.reference import reference_speed
from fuzzy_ctrl.shift import SHIFT_STATE, ShiftPhase, ShiftSequence
from fuzzy_ctrl.strategies import STRATEGIES, Sample, clamp, strategy
from hmcvt_ports import NOT_YET, Port, Ports

__all__ = ["PORTS", "SIGMA_FULL", "StartController"]

_N_REF = 1800.0 * math.pi / 30.0  # 1800 r/min [rad/s]: the inputs' start and reference value
_RPM = math.pi / 30.0  # [rad/s] per r/min
_UNSYNCHRONISED = 1.0e3  # c1_slip_speed's start value [rad/s]: never a physical slip

#: Inputs and outputs of :class:`StartController` (SI); the only place that names them.
PORTS = Ports(
    Port(
        "pedal",
        "input",
        "Accelerator pedal opening",
        start=0.5,
        min=0.0,
        max=1.0,
        reference=((0.0, 0.0), (1.0, 0.0), (3.0, 0.8), (10.0, 0.8)),
    ),
    Port(
        "engine_speed",
        "input",
        "Engine crankshaft speed",
        "rad/s",
        start=_N_REF,
        min=0.0,
        reference=tuple(
            (t, _N_REF + dip * _RPM)
            for t, dip in ((0.0, 0.0), (1.0, 0.0), (2.5, -250.0), (4.0, -60.0), (10.0, 40.0))
        ),
    ),
    Port(
        "engine_speed_target",
        "input",
        "Governor set point n_set of the engine (the plant's engine_speed_target)",
        "rad/s",
        start=_N_REF,
        min=0.0,
        reference=((0.0, _N_REF),),
    ),
    Port(
        "speed_ratio",
        "input",
        "Speed ratio output/engine",
        start=0.0,
        reference=((0.0, 0.0), (1.0, 0.0), (8.0, 0.55), (10.0, 0.6)),
    ),
    Port(
        "c1_slip_speed",
        "input",
        "Slip speed of clutch c1 at the output shaft (the plant's); the start value 1000 "
        "means not synchronised: left unwired, the controller never enters HM1",
        "rad/s",
        start=_UNSYNCHRONISED,
        min=-1.0e4,
        max=1.0e4,
        reference=((0.0, 25.0), (9.3, 25.0), (9.6, 0.0), (10.0, 0.0)),
    ),
    Port("sigma_cmd", "output", "Commanded pump displacement ratio", variability="discrete"),
    Port(
        "sigma_rate",
        "output",
        "Rate of sigma_cmd over the last period",
        "1/s",
        variability="discrete",
    ),
    Port(
        "intention",
        "output",
        "Driving intention I on the universe 0..8",
        variability="discrete",
    ),
    Port(
        "speed_deviation",
        "output",
        "Engine-speed deviation E in universe units, -5..5 (continuous, docs/controller.md)",
        variability="discrete",
    ),
    Port(
        "engine_speed_reference",
        "output",
        "Target speed n_t on the governor's droop line for the intention (0 before a sample)",
        "rad/s",
        variability="discrete",
    ),
    Port("start_complete", "output", "HM0 start finished", kind=bool),
    Port("c0_release", "output", "Release of clutch c0 began (torque phase; latched)", kind=bool),
    Port("c1_engage", "output", "Fill of clutch c1 began (the shift; latched)", kind=bool),
    Port("protection_active", "output", "Stall protection holds or backs off sigma", kind=bool),
    Port(
        "c0_pressure_cmd",
        "output",
        "Commanded apply pressure of clutch c0 (shift_apply_pressure before the shift)",
        "Pa",
        variability="discrete",
    ),
    Port(
        "c1_pressure_cmd",
        "output",
        "Commanded apply pressure of clutch c1 (0 before the shift)",
        "Pa",
        variability="discrete",
    ),
    Port(
        "shift_phase",
        "output",
        "Shift phase: 0 HM0, 1 c1 fill, 2 torque phase, 3 inertia phase, 4 HM1, 5 aborted",
        kind=int,
    ),
    Port(
        "sigma_full_time",
        "output",
        "Sample instant sigma_cmd first reached 1 (-1 before)",
        "s",
        variability="discrete",
    ),
    Port(
        "sigma_last_full_time",
        "output",
        "Sample instant of sigma_cmd's last arrival at 1 before the shift began, held from "
        "then on: the end of the HM0 start (-1 while sigma_cmd is below 1)",
        "s",
        variability="discrete",
    ),
    Port(
        "shift_begin_time",
        "output",
        "Sample instant c1_engage first became true (-1 before)",
        "s",
        variability="discrete",
    ),
    Port(
        "c0_release_time",
        "output",
        "Sample instant c0_release first became true (-1 before)",
        "s",
        variability="discrete",
    ),
)
#: sigma_cmd counts as at 1 from here on (float tolerance of the clamp).
SIGMA_FULL = 1.0 - 1e-9
#: State after :meth:`StartController.reset`; its keys are the keys of the state.
_INITIAL_STATE = MappingProxyType(
    {
        "next_sample": 0,
        "pedal_filtered": 0.0,
        "filter_ready": False,
        "sigma_cmd": 0.0,
        "sigma_rate": 0.0,
        "intention": 0.0,
        "speed_deviation": 0.0,
        "engine_speed_reference": 0.0,
        "hold": False,
        "backoff": False,
        "released": False,
        **SHIFT_STATE,
        "measured": False,
        "waited": False,
        "sigma_full_time": NOT_YET,
        "sigma_last_full_time": NOT_YET,
        "shift_begin_time": NOT_YET,
        "c0_release_time": NOT_YET,
        **{key: value for s in STRATEGIES for key, value in s.state.items()},
    }
)
_WINDOWS = ("ratio_window", "engine_window")
_SLIP = PORTS.c1_slip_speed.name
_HM1 = int(ShiftPhase.HM1)  # a plain int: cheaper to compare than the IntEnum member
_TIME_TOL = 1e-9  # fraction of a period: guards k*T against rounding


class StartController:
    """HM0 start controller, sampled with period ``sample_time_s``.

    Each sample: filter the pedal and identify the intention I; place the target
    speed n_t = n_set (1 - droop f(I)) on the governor's droop line; quantize the
    deviation in droop bands to E = k (n_e - n_t) / (droop n_set) clamped to
    [-5, 5]; get the rate from the strategy (:mod:`fuzzy_ctrl.strategies`: fuzzy U(I, E),
    ramp, or ramp + PI on (n_e - n_t) / n_t) and integrate sigma_cmd, clamped to [0, 1]; apply stall
    protection (on (n_e - n_t) / n_t) and pedal release; detect the end of the
    start and run the HM0 -> HM1 shift (:mod:`fuzzy_ctrl.shift`); in HM1 the increment's
    sign is reversed and sigma_cmd ranges over [-1, 1]. See docs/controller.md.

    Parameters
    ----------
    params : ControllerParams
    """

    #: Inputs and outputs (:data:`PORTS`).
    ports = PORTS

    def __init__(self, params: ControllerParams) -> None:
        if not isinstance(params, ControllerParams):
            raise ControllerError(f"params must be ControllerParams, got {type(params).__name__}")
        self.params = params
        peaks = params.sets.peaks()
        shape = (params.intention.pedal_plateau_end, params.intention.pedal_small_peak, peaks[0])
        self.intention_fis = intention_fis(*shape)
        self.intention_table = intention_table(*shape)
        self.rate_fis = rate_fis(*peaks)
        self.table = QueryTable(
            query_table(self.rate_fis), int(INTENTION_RANGE[0]), int(DEVIATION_RANGE[0])
        )
        c = params.control
        self.sample_time_s = c.sample_period
        flat = [u for row in self.table.rows for u in row]
        #: Rate limits of every strategy [1/s]: what the fuzzy table can give.
        self.rate_limits = tuple(
            c.scale_factor * u / c.sample_period for u in (min(flat), max(flat))
        )
        self._alpha = (
            1.0
            if params.intention.pedal_filter_time_constant == 0.0
            else -math.expm1(-c.sample_period / params.intention.pedal_filter_time_constant)
        )
        self.shift = ShiftSequence(params)  # fuzzy_ctrl.shift
        self._strategy = strategy(c.strategy)  # fuzzy_ctrl.strategies
        self.reset()

    def reset(self) -> None:
        """Return to the initial state: sigma_cmd = 0, no sample taken."""
        self._restore(_INITIAL_STATE)
        self._notices: list[str] = []

    def drain_notices(self) -> list[str]:
        """Return the notices since the last call (things a host should log), and forget them.

        The controller emits two, both for a master that starts every connector at 0.0: when
        it is stepped with both engine speeds at 0 before any real measurement (it then holds
        sigma_cmd and skips the sample instead of refusing the inputs), and when
        ``c1_slip_speed`` has read exactly 0 since the c1 fill began
        (:data:`fuzzy_ctrl.shift.UNWIRED_NOTICE`: it never enters HM1 then).
        """
        notices, self._notices = self._notices, []
        return notices

    def _restore(self, state: Mapping) -> None:
        """Take the values of ``state``, with private copies of the windows."""
        self._s = {k: state[k] for k in _INITIAL_STATE}
        for k in _WINDOWS:
            self._s[k] = list(state[k])

    def get_state(self) -> dict:
        """Return the complete state (plain floats, ints, bools, lists)."""
        state = dict(self._s)
        for k in _WINDOWS:
            state[k] = list(self._s[k])
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` exactly.

        Parameters
        ----------
        state : dict
            As returned by :meth:`get_state` (plain values, picklable).

        Raises
        ------
        ControllerError
            If a key is missing.
        """
        missing = [k for k in _INITIAL_STATE if k not in state]
        if missing:
            raise ControllerError(f"controller state lacks keys {missing}")
        self._restore(state)

    def outputs(self) -> dict[str, float | bool]:
        """Return the outputs held since the last sample.

        Returns
        -------
        dict
            The outputs of :data:`PORTS`: ``sigma_cmd`` [1], ``sigma_rate`` [1/s],
            ``intention`` [1], ``speed_deviation`` E [1] (universe units, -5..5, continuous),
            ``engine_speed_reference`` n_t [rad/s] (0 before the first sample),
            the bool flags ``start_complete``, ``c0_release``, ``c1_engage``,
            ``protection_active``, the clutch commands ``c0_pressure_cmd`` and
            ``c1_pressure_cmd`` [Pa], ``shift_phase`` (:class:`~fuzzy_ctrl.shift.ShiftPhase`)
            and the sample instants of the start's events [s] (-1 before they happen):
            ``sigma_full_time``, ``sigma_last_full_time``, ``shift_begin_time``,
            ``c0_release_time``.
        """
        s = self._s
        c0, c1 = self.shift.pressures(s["shift_phase"], s["shift_samples"])
        return {
            "sigma_cmd": s["sigma_cmd"],
            "sigma_rate": s["sigma_rate"],
            "intention": s["intention"],
            "speed_deviation": s["speed_deviation"],
            "engine_speed_reference": s["engine_speed_reference"],
            "start_complete": s["start_complete"],
            "c0_release": s["c0_release"],
            "c1_engage": s["c1_engage"],
            "protection_active": s["hold"] or s["backoff"],
            "c0_pressure_cmd": c0,
            "c1_pressure_cmd": c1,
            "shift_phase": s["shift_phase"],
            "sigma_full_time": s["sigma_full_time"],
            "sigma_last_full_time": s["sigma_last_full_time"],
            "shift_begin_time": s["shift_begin_time"],
            "c0_release_time": s["c0_release_time"],
        }

    def step(self, t_s: float, h_s: float, inputs: dict[str, float]) -> None:
        """Run every sample instant k*T within [t_s, t_s + h_s).

        Inputs are held constant over the step (zero-order hold); ``h_s`` may be
        smaller or larger than the period.

        Parameters
        ----------
        t_s : float, >= 0
            Step start [s].
        h_s : float, >= 0
            Step size [s].
        inputs : dict
            The inputs of :data:`PORTS`: ``pedal`` [1] within [0, 1], ``engine_speed``
            [rad/s] >= 0, ``engine_speed_target`` (the governor set point n_set) [rad/s] > 0,
            ``speed_ratio`` [1], ``c1_slip_speed`` [rad/s] within [-1e4, 1e4] (may be left out:
            then its start value, 1e3, "not synchronised", as an unwired FMU input). Until the
            first real sample, both engine speeds at 0 mean "no measurement yet": the step
            holds sigma_cmd (:meth:`drain_notices`).

        Raises
        ------
        ControllerError
            For a bad time, step size or input (naming value and allowed range).
        """
        if not (math.isfinite(t_s) and t_s >= 0.0):
            raise ControllerError(f"step start time must be finite and >= 0 s, got {t_s}")
        if not (math.isfinite(h_s) and h_s >= 0.0):
            raise ControllerError(f"step size must be finite and >= 0 s, got {h_s}")
        if h_s > self.params.control.max_step:
            raise ControllerError(
                f"step size {h_s!r} s exceeds control_max_step = {self.params.control.max_step!r} s"
                " (the largest step the controller takes; raise it to allow longer steps)"
            )
        if _SLIP not in inputs:  # a host without clutch feedback: c1 never synchronises
            inputs = {**inputs, _SLIP: PORTS.c1_slip_speed.start}
        pedal, n_e, n_set, ratio, slip = PORTS.read_inputs(inputs, "controller", ControllerError)
        if n_set == 0.0 and n_e == 0.0 and not self._s["measured"]:
            if not self._s["waited"]:  # a master that starts its connectors at 0 (fmpy.ssp)
                self._s["waited"] = True
                self._notices.append(
                    f"no measurement yet at t = {t_s!r} s (engine_speed and engine_speed_target "
                    "are 0): sigma_cmd is held until the first real sample"
                )
            return
        if n_set == 0.0:
            raise ControllerError(
                "controller input engine_speed_target must be > 0 rad/s to form the relative "
                "speed deviation, got 0.0"
            )
        self._s["measured"] = True
        period = self.sample_time_s
        k = max(self._s["next_sample"], math.ceil(t_s / period - _TIME_TOL))
        end = (t_s + h_s) / period - _TIME_TOL
        while k < end:
            self._sample(k * period, pedal, n_e, n_set, ratio, slip)
            k += 1
            self._s["next_sample"] = k

    def _sample(
        self, t_s: float, pedal: float, n_e: float, n_set: float, ratio: float, slip: float
    ) -> None:
        s, p, period = self._s, self.params, self.sample_time_s
        previous = s["pedal_filtered"] if s["filter_ready"] else pedal
        filtered = previous + self._alpha * (pedal - previous)
        s["pedal_filtered"], s["filter_ready"] = filtered, True
        pedal_rate = clamp((filtered - previous) / period, *PEDAL_RATE_RANGE)
        intention = lookup(
            self.intention_table, self.intention_fis, p.intention.lookup_mode, pedal, pedal_rate
        )
        n_t = reference_speed(n_set, intention, p.reference)
        deviation = (n_e - n_t) / n_t
        band = (n_e - n_t) / (p.reference.droop * n_set)  # in droop bands
        e = clamp(p.control.quantization_factor * band, *DEVIATION_RANGE)
        pr = p.protection
        if deviation < pr.hold_deviation:
            s["hold"] = True
        elif deviation > pr.release_deviation:
            s["hold"] = False
        s["backoff"] = deviation < pr.backoff_deviation
        s["released"] = pedal < p.release.pedal_threshold
        sigma = s["sigma_cmd"]
        hm1 = s["shift_phase"] == _HM1
        sign, low = (-1.0, -1.0) if hm1 else (1.0, 0.0)  # HM1: the ratio rises as sigma falls
        if s["released"] and (hm1 or not s["start_complete"]):
            new = sigma - sign * (p.release.sigma_rate * period)
        elif s["backoff"]:
            new = sigma - sign * (pr.backoff_rate * period)
        elif s["hold"]:
            new = sigma
        else:
            sample = Sample(pedal, intention, e, deviation)
            step = self._strategy.increment(self, s, sample)
            if hm1 and deviation < 0.0:  # HM1: the ratio rises only with speed in hand
                step = min(step, 0.0)
            new = sigma + sign * step
        new = clamp(new, low, 1.0)
        s["sigma_rate"] = (new - sigma) / period
        s["sigma_cmd"], s["intention"], s["speed_deviation"] = new, intention, e
        s["engine_speed_reference"] = n_t
        if not s["c1_engage"]:  # the start: sigma_cmd's arrivals at 1 until the shift
            if new < SIGMA_FULL:
                s["sigma_last_full_time"] = NOT_YET
            elif sigma < SIGMA_FULL or s["sigma_last_full_time"] == NOT_YET:
                s["sigma_last_full_time"] = t_s
        if new >= SIGMA_FULL and s["sigma_full_time"] == NOT_YET:
            s["sigma_full_time"] = t_s
        notice = self.shift.update(s, ratio, n_e, slip)
        if s["c1_engage"] and s["shift_begin_time"] == NOT_YET:
            s["shift_begin_time"] = t_s
        if s["c0_release"] and s["c0_release_time"] == NOT_YET:
            s["c0_release_time"] = t_s
        if notice:
            self._notices.append(notice)
