"""The HM0 start-up plant: physical and identified models behind one stepping API."""

import math
from typing import Any, ClassVar

import numpy as np

from hmcvt_plant import engine, hydraulics, identified
from hmcvt_plant.dynamics import STATE_NAMES, ModelConstants, derivatives
from hmcvt_plant.errors import ParameterError, PlantError
from hmcvt_plant.events import substep
from hmcvt_plant.params import PlantParams
from hmcvt_ports import Coded, Port, Ports

__all__ = [
    "MODELS",
    "MODEL_PARAMETER",
    "PORTS",
    "IdentifiedPlant",
    "PhysicalPlant",
    "Plant",
    "PlantModel",
]


class PlantModel(Coded):
    """The plant models; FMU parameter ``plant_model`` is the code."""

    PHYSICAL = 0  #: the full nonlinear model, :class:`PhysicalPlant`
    IDENTIFIED = 1  #: the third-order identified model, :class:`IdentifiedPlant`


#: Plant model names in code order (``Plant(p, model=...)``, the ``model`` of each class).
MODELS = PlantModel.names()

#: The FMU parameter that selects the model (a :class:`PlantModel` code).
MODEL_PARAMETER = Port(
    "plant_model",
    "parameter",
    "Model: 0 physical, 1 identified (identified_* coefficients, default eq. 9)",
    kind=int,
    start=PlantModel.PHYSICAL.value,
    min=min(PlantModel).value,
    max=max(PlantModel).value,
)

#: Inputs and outputs of both models (SI); the only place that names them.
PORTS = Ports(
    Port(
        "pedal",
        "input",
        "Accelerator pedal opening",
        start=0.6,
        min=0.0,
        max=1.0,
        reference=((0.0, 0.6), (1.0, 0.6), (3.0, 0.7), (10.0, 0.7)),
    ),
    Port(
        "sigma_cmd",
        "input",
        "Commanded pump displacement ratio",
        start=0.5,
        min=0.0,
        max=1.0,
        reference=((0.0, 0.0), (1.0, 0.0), (6.0, 0.9), (10.0, 0.9)),
    ),
    Port("engine_speed", "output", "Engine crankshaft speed", "rad/s"),
    Port("engine_speed_target", "output", "Governed engine target speed for the pedal", "rad/s"),
    Port("output_speed", "output", "Transmission output shaft speed", "rad/s"),
    Port("motor_speed", "output", "Hydraulic motor shaft speed", "rad/s"),
    Port("speed_ratio", "output", "Speed ratio output/engine"),
    Port("sigma", "output", "Pump displacement ratio (after the actuator lag)"),
    Port("pressure_difference", "output", "High minus low loop pressure", "Pa"),
    Port("pump_flow", "output", "Pump geometric flow", "m3/s"),
    Port("motor_flow", "output", "Motor geometric flow", "m3/s"),
    Port("leakage_flow", "output", "Laminar leakage flow", "m3/s"),
    Port("engine_torque", "output", "Engine torque", "N.m"),
    Port("pump_torque", "output", "Pump shaft torque", "N.m"),
    Port("vehicle_speed", "output", "Tractor forward speed", "m/s"),
    Port("vehicle_acceleration", "output", "Tractor acceleration", "m/s2"),
    Port("vehicle_jerk", "output", "Tractor jerk", "m/s3"),
    Port("hm0_end_speed_ratio", "output", "Speed ratio reached at sigma = 1 (end of HM0)"),
)


class Plant:
    """HM0 start-up plant with the stepping API of docs/conventions.md.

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
        self._u = (pedal, 0.0)

    def get_state(self) -> dict[str, Any]:
        """Return the complete state as plain, picklable values.

        Returns
        -------
        dict
            ``model``, ``time`` [s], ``x`` (list, SI), ``mode``, ``u`` (list [1]):
            floats, ints, strings and lists only.
        """
        return {
            "model": self.model,
            "time": self._time,
            "x": list(self._x),
            "mode": self._mode,
            "u": list(self._u),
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
        n = self.n_states
        try:
            model = state["model"]
            x = [float(v) for v in state["x"]]
            u = tuple(float(v) for v in state["u"])
            mode = int(state["mode"])
            time = float(state["time"])
        except (KeyError, TypeError, ValueError) as err:
            raise PlantError(f"malformed plant state: {err}") from err
        if model != self.model or len(x) != n or len(u) != 2 or mode not in (-1, 0, 1):
            raise PlantError(
                f"plant state does not fit a {self.model!r} plant: model {model!r}, "
                f"{len(x)} states (need {n}), mode {mode} (allowed -1, 0, 1)"
            )
        self._time, self._x, self._mode = time, x, mode
        self._u = (u[0], u[1])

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
            the time one step takes (600 s of simulated time: about 1.5 s of RK4 here).
        inputs : dict
            ``pedal`` and ``sigma_cmd``, each within [0, 1] (:data:`PORTS`).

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
        x, mode = self._advance(t_s, h_s, self._x, u)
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
    """The full nonlinear HM0 model (docs/plant.md): RK4 with explicit breakaway."""

    model = "physical"
    n_states = len(STATE_NAMES)

    def _prepare(self) -> None:
        self.constants = ModelConstants.from_params(self.params)

    def _initial_state(self, pedal: float) -> list[float]:
        p = self.params
        w_e = engine.no_load_speed(pedal, p.engine, p.governor)
        t_e = engine.governor_torque(
            w_e, engine.target_speed(pedal, p.engine), p.engine, p.governor
        )
        return [w_e, t_e, 0.0, 0.0, 0.0]

    def _advance(
        self, t_s: float, h_s: float, x: list[float], u: tuple[float, ...]
    ) -> tuple[tuple[float, ...], int]:
        x = tuple(x)
        n = max(1, math.ceil(h_s / self.params.numerics.max_step - 1e-9))
        dt = h_s / n
        mode = self._mode
        stall = self.params.engine.stall_speed
        for k in range(n):
            x, mode = substep(x, u, self.constants, mode, dt)
            if not x[0] >= stall:
                raise PlantError(
                    f"engine stalled at t = {t_s + (k + 1) * dt:.6g} s: engine_speed "
                    f"{x[0]!r} rad/s fell below engine_stall_speed {stall!r} rad/s"
                )
        return x, mode

    def outputs(self) -> dict[str, float]:
        """Return the outputs at the end of the last step (SI, :data:`PORTS`)."""
        c = self.constants
        p = self.params
        e, h, d = p.engine, p.hydraulic, p.driveline
        x = tuple(self._x)
        w_e, t_e, sig, dp, w_m = x
        k = derivatives(self._time, x, self._u, c, self._mode)
        if self._mode == 0:
            jerk_m = 0.0
        else:
            sgn_dp = 1.0 if dp >= 0.0 else -1.0
            ddw = (
                h.motor_displacement * k[3] * (1.0 - h.motor_torque_loss * self._mode * sgn_dp)
                - h.motor_damping * k[4]
            )
            jerk_m = ddw / c.inertia
        w_o = w_m / d.gear_ratio
        q_pump = hydraulics.pump_flow(sig, w_e, h)
        end_ratio = max(0.0, (hydraulics.pump_flow(1.0, w_e, h) - c.leakage * dp)) / (
            h.motor_displacement * d.gear_ratio * w_e
        )
        return {
            "engine_speed": w_e,
            "engine_speed_target": engine.target_speed(self._u[0], e),
            "output_speed": w_o,
            "motor_speed": w_m,
            "speed_ratio": w_o / w_e,
            "sigma": sig,
            "pressure_difference": dp,
            "pump_flow": q_pump,
            "motor_flow": h.motor_displacement * w_m,
            "leakage_flow": c.leakage * dp,
            "engine_torque": t_e,
            "pump_torque": hydraulics.pump_torque(sig, dp, h),
            "vehicle_speed": c.speed_gain * w_m,
            "vehicle_acceleration": c.speed_gain * k[4],
            "vehicle_jerk": c.speed_gain * jerk_m,
            "hm0_end_speed_ratio": end_ratio,
        }

    def diagnostics(self) -> dict[str, float]:
        """Return internal quantities that are not FMU outputs.

        Keys: ``relief_flow`` [m^3/s], ``line_pressure_a``, ``line_pressure_b`` [Pa],
        ``load_torque`` (resistance at the motor shaft) [N*m], ``governor_torque``
        [N*m], ``motion_mode`` (0 stuck, +1 / -1 moving), ``bench_engine_torque``
        (the torque a bench applies to the crankshaft to hold its speed; 0 unless
        ``engine_bench_mode`` is 1) [N*m] and ``time`` [s].
        """
        c = self.constants
        p = self.params
        h = p.hydraulic
        w_e, t_e, sig, dp, w_m = self._x
        q_net = hydraulics.pump_flow(sig, w_e, h) - h.motor_displacement * w_m - c.leakage * dp
        relief = q_net - hydraulics.relief_limited_rate(dp, q_net, h)
        p_a, p_b = hydraulics.line_pressures(dp, h)
        w_t = engine.target_speed(self._u[0], p.engine)
        if self._mode == 0:
            load = (1.0 - h.motor_torque_loss) * h.motor_displacement * dp
        else:
            load = c.resistance * self._mode
        t_pump = hydraulics.pump_torque(sig, dp, h) / h.pump_gear_ratio
        bench = t_pump + p.engine.accessory_torque - t_e if p.engine.bench_mode == 1 else 0.0
        return {
            "relief_flow": relief,
            "line_pressure_a": p_a,
            "line_pressure_b": p_b,
            "load_torque": load,
            "governor_torque": engine.governor_torque(w_e, w_t, p.engine, p.governor),
            "motion_mode": float(self._mode),
            "bench_engine_torque": bench,
            "time": self._time,
        }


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
        i = p.identified
        self._id_factors = identified.lag_factors(
            (i.a3, i.a2, i.a1, 1.0), p.hydraulic.actuator_time_constant
        )
        self._id_a, self._id_b = identified.lag_state_space(i.gain, self._id_factors)
        self._zoh_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def _initial_state(self, pedal: float) -> list[float]:
        return [0.0, 0.0, 0.0]

    def _advance(
        self, t_s: float, h_s: float, x: list[float], u: tuple[float, ...]
    ) -> tuple[list[float], int]:
        phi, gamma = self._zoh(h_s)
        return (phi @ np.asarray(x) + gamma * u[1]).tolist(), 0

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
        sig, eps, eps_dot = self._x
        _, a, b = self._id_factors
        eps_ddot = (p.identified.gain * sig - eps - b * eps_dot) / a
        w_e = engine.no_load_speed(pedal, e, p.governor)
        w_o = eps * w_e
        wheel = v.wheel_radius / d.final_drive_ratio
        return {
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
            "vehicle_acceleration": wheel * eps_dot * w_e,
            "vehicle_jerk": wheel * eps_ddot * w_e,
            "hm0_end_speed_ratio": p.identified.gain,
        }


def _model_class(name: object) -> type[Plant]:
    """Return the Plant subclass of a model name in :data:`MODELS`."""
    for cls in (PhysicalPlant, IdentifiedPlant):
        if cls.model == name:
            return cls
    raise ParameterError(f"plant model must be one of {MODELS}, got {name!r}")
