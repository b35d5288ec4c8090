"""The start-up plant (HM0, the shift, HM1): physical and identified models, one API."""

import copy
import math
from typing import Any, ClassVar

import numpy as np

from hmcvt_plant import engine, hydraulics, identified, readout, shifting
from hmcvt_plant.clutch import DeadTime
from hmcvt_plant.errors import ParameterError, PlantError
from hmcvt_plant.params import PlantParams
from hmcvt_plant.plant_ports import MODEL_PARAMETER, MODELS, PORTS, PlantModel
from hmcvt_plant.run_metrics import RunMetrics
from hmcvt_plant.transmission import LOCKED, N_STATES, Mode, TransmissionConstants
from hmcvt_ports import Ports

__all__ = [
    "MODELS",
    "MODEL_PARAMETER",
    "PORTS",
    "IdentifiedPlant",
    "PhysicalPlant",
    "Plant",
    "PlantModel",
]


class Plant:
    """Start-up plant (HM0, shift, HM1) with the stepping API of docs/conventions.md.

    Two models share this interface (``reset``, ``step``, ``outputs``, ``get_state``,
    ``set_state``) and :data:`PORTS`: :class:`PhysicalPlant`, the full nonlinear model,
    and :class:`IdentifiedPlant`, a third-order identified model (default paper eq. 9)
    simulated exactly (ZOH). ``Plant(p)`` gives a PhysicalPlant and
    ``Plant(p, model="identified")`` an IdentifiedPlant, as ``pathlib.Path`` gives a
    ``PosixPath``: the model is chosen once, at construction.

    Parameters
    ----------
    p : PlantParams
    model : {"physical", "identified"} or None
        A name of :data:`MODELS`; None: the class's own model (``"physical"`` for Plant).

    Notes
    -----
    Initial state: sigma = 0, dp = 0, vehicle at rest, engine at the no-load governed
    speed of ``p.initial.pedal``: an equilibrium while that pedal is applied; another
    pedal moves the engine through its governor from the first step on. With
    ``p.engine.bench_mode == 1`` the engine speed stays at that value (a bench holds it;
    ``PhysicalPlant.diagnostics()["bench_engine_torque"]`` is the torque it applies).
    """

    #: Name of the model in :data:`MODELS`.
    model: ClassVar[str] = ""
    #: Inputs and outputs, the same for every model.
    ports: ClassVar[Ports] = PORTS
    #: Number of continuous states.
    n_states: ClassVar[int] = 0

    def __new__(cls, *args: Any, **kwargs: Any) -> "Plant":
        if cls is Plant:
            name = kwargs.get("model", args[1] if len(args) > 1 else None)
            cls = _model_class(MODELS[0] if name is None else name)
        return super().__new__(cls)

    def __init__(self, p: PlantParams, model: str | None = None) -> None:
        if not isinstance(p, PlantParams):
            raise ParameterError(f"p must be a PlantParams, got {type(p).__name__}")
        if model is not None and model != self.model:
            raise ParameterError(
                f"plant model must be one of {MODELS}, got {model!r} for a {type(self).__name__}"
            )
        self.params = p
        self._prepare()
        self.reset()

    def _prepare(self) -> None:
        """Compute what the model derives once from its parameters."""

    # ------------------------------------------------------------------ state
    def _initial_state(self, pedal: float) -> list[float]:
        raise NotImplementedError

    def reset(self) -> None:
        """Return to the initial state (time 0, at rest, sigma = 0)."""
        pedal = self.params.initial.pedal
        self._time = 0.0
        self._x = self._initial_state(pedal)
        self._mode = 0
        self._u = (pedal, 0.0, *tuple(float(q.start) for q in PORTS.inputs[2:]))
        self._reset_extra()
        self._metrics = RunMetrics()
        self._begin(self._time)
        self._begun = False  # taken again at the first step, at its start time

    def _begin(self, t_s: float) -> None:
        """Take the run metrics' first sample: the present state at ``t_s``."""
        raise NotImplementedError

    def _reset_extra(self) -> None:
        """Reset what a model keeps beside ``x`` (nothing by default)."""

    def _extra_state(self) -> dict[str, Any]:
        """Return what a model keeps beside ``x`` as plain values (nothing by default)."""
        return {}

    def _set_extra_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`_extra_state` (nothing by default)."""

    def _mode_state(self) -> Any:
        return self._mode

    def _parse_mode(self, value: Any) -> Any:
        mode = int(value)
        if mode != 0:
            raise ValueError(f"mode {mode} (allowed 0)")
        return mode

    def get_state(self) -> dict[str, Any]:
        """Return the complete state as plain, picklable values.

        Returns
        -------
        dict
            ``model``, ``time`` [s], ``x`` (list, SI), ``mode``, ``u`` (list, the
            inputs of :data:`PORTS`, SI), ``metrics`` (the running metrics),
            ``metrics_begun`` and, for the physical model, the clutch commands in their
            dead time: floats, ints, bools, strings and lists.
        """
        return {
            "model": self.model,
            "time": self._time,
            "x": list(self._x),
            "mode": self._mode_state(),
            "u": list(self._u),
            "metrics": self._metrics.get_state(),
            "metrics_begun": self._begun,
            **self._extra_state(),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` exactly.

        The continuation is bit-identical.

        Parameters
        ----------
        state : dict
            As returned by :meth:`get_state`.

        Raises
        ------
        PlantError
            If the state belongs to the other model or is malformed.
        """
        n, n_u = self.n_states, len(PORTS.inputs)
        try:
            model = state["model"]
            x = [float(v) for v in state["x"]]
            u = tuple(float(v) for v in state["u"])
            time = float(state["time"])
        except (KeyError, TypeError, ValueError) as err:
            raise PlantError(f"malformed plant state: {err}") from err
        if model != self.model or len(x) != n or len(u) != n_u:
            raise PlantError(
                f"plant state does not fit a {self.model!r} plant: model {model!r}, "
                f"{len(x)} states (need {n}), {len(u)} inputs (need {n_u})"
            )
        try:
            mode = self._parse_mode(state["mode"])
            metrics = RunMetrics()
            metrics.set_state(state["metrics"])
            begun = state["metrics_begun"]
            if not isinstance(begun, bool):
                raise ValueError(f"metrics_begun must be true or false, got {begun!r}")
            self._set_extra_state(state)
        except (KeyError, TypeError, ValueError) as err:
            raise PlantError(f"plant state does not fit a {self.model!r} plant: {err}") from err
        self._time, self._x, self._mode = time, x, mode
        self._u, self._metrics, self._begun = u, metrics, begun

    # ------------------------------------------------------------------ stepping
    def step(self, t_s: float, h_s: float, inputs: dict[str, float]) -> None:
        """Advance from ``t_s`` to ``t_s + h_s``, inputs held.

        Parameters
        ----------
        t_s : float
            Start time of the step [s].
        h_s : float, > 0 and <= ``numerics_max_communication_step``
            Communication step [s]; the physical model uses ceil(h_s / max_step)
            equal RK4 sub-steps, the identified model one exact ZOH step. The limit bounds
            the time one step takes (600 s of simulated time: about 5 s of RK4 here).
        inputs : dict
            ``pedal`` and ``sigma_cmd``, each within [0, 1], ``c0_pressure_cmd`` and
            ``c1_pressure_cmd`` within [0, 4e6] Pa (:data:`PORTS`; ``CLUTCH_START`` holds
            the clutch commands of HM0).

        Raises
        ------
        PlantError
            For a bad input or step size, or when the engine stalls (the state is then
            left at the start of the step).
        """
        if not (math.isfinite(h_s) and h_s > 0.0):
            raise PlantError(f"step size h_s must be finite and > 0 s, got {h_s!r}")
        limit = self.params.numerics.max_communication_step
        if h_s > limit:
            raise PlantError(
                f"step size h_s = {h_s!r} s exceeds numerics_max_communication_step = {limit!r} s "
                "(the largest step the plant takes; raise it to allow longer steps)"
            )
        if not math.isfinite(t_s):
            raise PlantError(f"step start time t_s must be finite [s], got {t_s!r}")
        u = PORTS.read_inputs(inputs, "plant", PlantError)
        saved = copy.copy(self._metrics), self._begun
        if not self._begun:
            self._metrics = RunMetrics()
            self._begin(t_s)
            self._begun = True
        if self._metrics.in_start and u[3] != PORTS.c1_pressure_cmd.start:
            self._metrics.c1_command(t_s, self._x[0])
        try:
            x, mode = self._advance(t_s, h_s, self._x, u)
        except PlantError:
            self._metrics, self._begun = saved
            raise
        self._x, self._mode, self._u = list(x), mode, u
        self._time = t_s + h_s

    def _advance(
        self, t_s: float, h_s: float, x: list[float], u: tuple[float, ...]
    ) -> tuple[Any, int]:
        """Return the state and the motion mode after a step of ``h_s`` from ``x``."""
        raise NotImplementedError

    def outputs(self) -> dict[str, float]:
        """Return the outputs at the end of the last step.

        Returns
        -------
        dict of str to float
            The outputs of :data:`PORTS` (SI), docs/conventions.md.
        """
        raise NotImplementedError


class PhysicalPlant(Plant):
    """The full nonlinear model (docs/plant.md): HM0, clutches c0 and c1, the shift, HM1.

    RK4 sub-steps with the vehicle's breakaway and stop and each clutch's lock and
    breakaway located inside them (:mod:`hmcvt_plant.shifting`). With the clutch
    commands at their start values (c0 applied, c1 open) it is the HM0 plant bit for bit.
    """

    model = "physical"
    n_states = N_STATES

    def _prepare(self) -> None:
        self.constants = TransmissionConstants.from_params(self.params)

    def _initial_state(self, pedal: float) -> list[float]:
        p = self.params
        w_e = engine.no_load_speed(pedal, p.engine, p.governor)
        t_e = engine.governor_torque(
            w_e, engine.target_speed(pedal, p.engine), p.engine, p.governor
        )
        c0, c1 = (float(q.start) for q in PORTS.inputs[2:4])
        return [w_e, t_e, 0.0, 0.0, 0.0, 0.0, c0, c1] + [0.0] * (N_STATES - 8)

    def _reset_extra(self) -> None:
        p = self.params
        self._mode = Mode(LOCKED, 1, 0)
        self._lines = (DeadTime(p.c0.dead_time, self._u[2]), DeadTime(p.c1.dead_time, self._u[3]))

    def _begin(self, t_s: float) -> None:
        u = self._u[:2] + tuple(line.effective for line in self._lines)
        shifting.begin(t_s, tuple(self._x), self._mode, u, self._metrics, self.constants)

    def _mode_state(self) -> list[int]:
        return list(self._mode)

    def _parse_mode(self, value: Any) -> Mode:
        c0, c1, vehicle = (int(v) for v in value)
        if not {c0, c1, vehicle} <= {-1, 0, 1}:
            raise ValueError(f"mode {value!r}: c0, c1, vehicle each -1, 0 or 1")
        return Mode(c0, c1, vehicle)

    def _extra_state(self) -> dict[str, Any]:
        return {"commands": [line.get_state() for line in self._lines]}

    def _set_extra_state(self, state: dict[str, Any]) -> None:
        lines = (DeadTime(self.params.c0.dead_time, 0.0), DeadTime(self.params.c1.dead_time, 0.0))
        for line, saved in zip(lines, state["commands"], strict=True):
            line.set_state(saved)
        self._lines = lines

    def _advance(
        self, t_s: float, h_s: float, x: list[float], u: tuple[float, ...]
    ) -> tuple[tuple[float, ...], Mode]:
        saved = [line.get_state() for line in self._lines]
        for line, command in zip(self._lines, u[2:], strict=True):
            line.receive(t_s, command)
        try:
            return shifting.advance(
                t_s, h_s, tuple(x), self._mode, u[:2], self._lines, self._metrics, self.constants
            )
        except PlantError:
            for line, back in zip(self._lines, saved, strict=True):
                line.set_state(back)
            raise

    def outputs(self) -> dict[str, float]:
        """Return the outputs at the end of the last step (SI, :data:`PORTS`)."""
        u = self._u[:2] + tuple(line.effective for line in self._lines)
        return readout.outputs(tuple(self._x), u, self._mode, self._metrics, self.constants)

    def diagnostics(self) -> dict[str, float]:
        """Return internal quantities that are not FMU outputs.

        Keys: ``relief_flow`` [m^3/s], ``line_pressure_a``, ``line_pressure_b`` [Pa],
        ``load_torque`` (resistance at the motor shaft) [N*m], ``governor_torque``
        [N*m], ``motion_mode`` (0 stuck, +1 / -1 moving), ``bench_engine_torque``
        (the torque a bench applies to the crankshaft to hold its speed; 0 unless
        ``engine_bench_mode`` is 1) [N*m], ``time`` [s], the energy integrals of
        :data:`hmcvt_plant.transmission.ENERGY_NAMES` [J], ``kinetic_energy`` and
        ``compression_energy`` [J], ``c0_unlock_time`` and ``c1_lock_time`` (the last
        located instants c0 broke loose and c1 locked, -1 before) [s].
        """
        u = self._u[:2] + tuple(line.effective for line in self._lines)
        out = readout.diagnostics(tuple(self._x), u, self._mode, self.constants)
        out["time"] = self._time
        out["c0_unlock_time"] = self._metrics.c0_unlock_time
        out["c1_lock_time"] = self._metrics.c1_lock_time
        return out


class IdentifiedPlant(Plant):
    """An identified model from sigma_cmd to the speed ratio, simulated by exact ZOH steps.

    G(s) = K / (a3 s^3 + a2 s^2 + a1 s + 1), the ``identified_*`` parameters (default
    paper eq. 9), factored as K / ((T s + 1)(a s^2 + b s + 1))
    (:func:`hmcvt_plant.identified.lag_factors`). States (sigma [1], eps [1], d eps/dt
    [1/s]): sigma is the state of the first-order factor (for eq. 9 the displacement
    actuator), eps the speed ratio. The engine sits at the no-load governed speed of the
    pedal (the linearisation's assumption), so pressures and torques are not modelled and
    read 0 (the engine torque reads the accessory torque).
    """

    model = "identified"
    n_states = 3

    def _prepare(self) -> None:
        p = self.params
        if p.vehicle.draft_rise_force != 0.0:
            raise ParameterError(
                "the identified plant model has no load to raise: vehicle_draft_rise_force "
                f"must be 0 with plant_model identified, got {p.vehicle.draft_rise_force!r} N"
            )
        i = p.identified
        self._id_factors = identified.lag_factors(
            (i.a3, i.a2, i.a1, 1.0), p.hydraulic.actuator_time_constant
        )
        self._id_a, self._id_b = identified.lag_state_space(i.gain, self._id_factors)
        self._zoh_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def _initial_state(self, pedal: float) -> list[float]:
        return [0.0, 0.0, 0.0]

    def _begin(self, t_s: float) -> None:
        w_e, accel, jerk = self._motion(self._x, self._u[0])
        self._metrics.begin(t_s, w_e, 0.0)
        self._metrics.sample(t_s, accel, 0.0, w_e, jerk, 0.0)

    def _motion(self, x: list[float], pedal: float) -> tuple[float, float, float]:
        """Return (engine speed [rad/s], acceleration [m/s^2], jerk [m/s^3]) at ``x``."""
        p = self.params
        sig, eps, eps_dot = x
        _, a, b = self._id_factors
        eps_ddot = (p.identified.gain * sig - eps - b * eps_dot) / a
        w_e = engine.no_load_speed(pedal, p.engine, p.governor)
        wheel = p.vehicle.wheel_radius / p.driveline.final_drive_ratio
        return w_e, wheel * eps_dot * w_e, wheel * eps_ddot * w_e

    def _advance(
        self, t_s: float, h_s: float, x: list[float], u: tuple[float, ...]
    ) -> tuple[list[float], int]:
        """Exact ZOH over the same sub-steps as the physical model, the metrics sampled."""
        n = max(1, math.ceil(h_s / self.params.numerics.max_step - 1e-9))
        dt = h_s / n
        phi, gamma = self._zoh(dt)
        state = np.asarray(x)
        for j in range(n):
            state = phi @ state + gamma * u[1]
            w_e, accel, jerk = self._motion(state.tolist(), u[0])
            self._metrics.sample(t_s + (j + 1) * dt, accel, 0.0, w_e, jerk, 0.0)
        return state.tolist(), 0

    def _zoh(self, h_s: float) -> tuple[np.ndarray, np.ndarray]:
        if h_s not in self._zoh_cache:
            if len(self._zoh_cache) > 64:
                self._zoh_cache.clear()
            self._zoh_cache[h_s] = identified.zoh_discretize(self._id_a, self._id_b, h_s)
        return self._zoh_cache[h_s]

    def outputs(self) -> dict[str, float]:
        """Return the outputs at the end of the last step (SI, :data:`PORTS`)."""
        p = self.params
        e, h, d, v = p.engine, p.hydraulic, p.driveline, p.vehicle
        pedal = self._u[0]
        sig, eps, _ = self._x
        w_e, accel, jerk = self._motion(self._x, pedal)
        w_o = eps * w_e
        wheel = v.wheel_radius / d.final_drive_ratio
        out = {
            "engine_speed": w_e,
            "engine_speed_target": engine.target_speed(pedal, e),
            "output_speed": w_o,
            "motor_speed": w_o * d.gear_ratio,
            "speed_ratio": eps,
            "sigma": sig,
            "pressure_difference": 0.0,
            "pump_flow": hydraulics.pump_flow(sig, w_e, h),
            "motor_flow": h.motor_displacement * w_o * d.gear_ratio,
            "leakage_flow": 0.0,
            "engine_torque": e.accessory_torque,
            "pump_torque": 0.0,
            "vehicle_speed": wheel * w_o,
            "vehicle_acceleration": accel,
            "vehicle_jerk": jerk,
            "drawbar_pull": v.drawbar_force,
            "hm0_end_speed_ratio": p.identified.gain,
            **readout.clutch_outputs_hm0(w_e, w_o, self._u, p),
            **readout.metric_outputs(self._metrics),
        }
        return {name: out[name] for name in PORTS.output_names}


def _model_class(name: object) -> type[Plant]:
    """Return the Plant subclass of a model name in :data:`MODELS`."""
    for cls in (PhysicalPlant, IdentifiedPlant):
        if cls.model == name:
            return cls
    raise ParameterError(f"plant model must be one of {MODELS}, got {name!r}")
