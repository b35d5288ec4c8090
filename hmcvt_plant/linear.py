"""Linear analysis: analytic G1, G = G1 G2 on the motor shaft, numeric linearization."""

import math
from collections.abc import Callable, Sequence

import numpy as np

from hmcvt_plant import engine, hydraulics
from hmcvt_plant.dynamics import ModelConstants, derivatives
from hmcvt_plant.errors import PlantError
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN
from hmcvt_plant.params import PlantParams

__all__ = [
    "analytic_g1",
    "analytic_transfer",
    "compare_with_eq9",
    "eq9_comparison_table",
    "linearize",
    "operating_point",
    "paper_printed_g1",
]


#: Typical magnitude of each state (w_e, T_e, sigma, dp, w_m), SI: difference steps and
#: Newton tolerance are relative to it.
_STATE_SCALE = np.array([100.0, 100.0, 1.0, 1.0e7, 100.0])


def _jacobian(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, columns: Sequence[int], rel_step: float
) -> np.ndarray:
    """Return the columns of df/dx by central differences of rel_step * _STATE_SCALE."""
    out = []
    for j in columns:
        dx = np.zeros(len(x))
        dx[j] = rel_step * _STATE_SCALE[j]
        out.append((f(x + dx) - f(x - dx)) / (2.0 * dx[j]))
    return np.column_stack(out)


def analytic_g1(p: PlantParams) -> tuple[float, float, float, float]:
    """Return the coefficients (m1, A, B, C) of G1(s), sigma to eps.

    G1(s) = m1 / (A s^2 + B s + C). Consistent derivation on the motor shaft
    (docs/plant.md), engine speed, charge pressure and load held constant, dp > 0 and
    w_m > 0:
    m1 = (1 - C_f) q_m q_pmax / (i4 i), A = J_eq V0/beta_e,
    B = J_eq C_t + f_m V0/beta_e, C = f_m C_t + (1 - C_f) q_m^2.

    Parameters
    ----------
    p : PlantParams

    Returns
    -------
    tuple of float
        m1 [m^6/rad^2], A [m^3 kg m^2/(Pa rad)], B, C in consistent SI units.
    """
    c = ModelConstants.from_params(p)
    h, d = p.hydraulic, p.driveline
    q_m, c_f = h.motor_displacement, h.motor_torque_loss
    m1 = (1.0 - c_f) * q_m * h.pump_displacement / (h.pump_gear_ratio * d.gear_ratio)
    a = c.inertia * c.capacitance
    b = c.inertia * c.leakage + h.motor_damping * c.capacitance
    cc = h.motor_damping * c.leakage + (1.0 - c_f) * q_m**2
    return m1, a, b, cc


def paper_printed_g1(p: PlantParams) -> tuple[float, float, float, float]:
    """Return (m1, A, B, C) of G1 exactly as printed in the paper.

    The printed eq. 2 mixes the shafts; here J_o is the output-shaft inertia of the load
    (vehicle and wheels referred to the output shaft) and C_t the laminar leakage only,
    as printed.

    Parameters
    ----------
    p : PlantParams

    Returns
    -------
    tuple of float
        m1, A, B, C in SI, for comparison with :func:`analytic_g1`.
    """
    c = ModelConstants.from_params(p)
    h, d = p.hydraulic, p.driveline
    i = d.gear_ratio
    j_o = (c.inertia - h.motor_inertia) * i**2
    j_mix = j_o / i + h.motor_inertia
    c_t = hydraulics.laminar_leakage_conductance(h)
    m1 = (
        h.pump_displacement * (1.0 - h.motor_torque_loss) * h.motor_displacement / h.pump_gear_ratio
    )
    a = c.capacitance * j_mix
    b = c_t * j_mix + c.capacitance * h.motor_damping * i
    cc = c_t * h.motor_damping * i
    return m1, a, b, cc


def analytic_transfer(p: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """Return (num, den) of G(s) = G1(s) G2(s), like eq. 9.

    G2(s) = 1 / (T s + 1) is the displacement actuator. den is normalised to a
    constant term of 1; coefficients highest power first, as for
    ``scipy.signal.TransferFunction``.

    Parameters
    ----------
    p : PlantParams

    Returns
    -------
    tuple of ndarray
        num, shape (1,) [1]; den, shape (4,) [s^3, s^2, s, 1].
    """
    m1, a, b, cc = analytic_g1(p)
    t_act = p.hydraulic.actuator_time_constant
    den = np.polymul([t_act, 1.0], [a / cc, b / cc, 1.0])
    return np.array([m1 / cc]), den


def operating_point(p: PlantParams, pedal_frac: float, sigma_frac: float) -> list[float]:
    """Return the steady moving state at a pedal and sigma.

    Newton iteration on the five steady-state equations (numerical Jacobian); with
    ``engine_bench_mode`` 1 the engine speed stays at the no-load governed speed and
    the other four are solved.

    Parameters
    ----------
    p : PlantParams
    pedal_frac : float within [0, 1]
        Accelerator pedal opening.
    sigma_frac : float within [0, 1]
        Pump displacement ratio (held: sigma_cmd = sigma).

    Returns
    -------
    list of 5 float
        (w_e [rad/s], T_e [N*m], sigma [1], dp [Pa], w_m [rad/s]).

    Raises
    ------
    PlantError
        If pedal or sigma is outside [0, 1] or no moving equilibrium exists.
    """
    for name, value in (("pedal", pedal_frac), ("sigma", sigma_frac)):
        if not 0.0 <= value <= 1.0:
            raise PlantError(f"{name} must be within [0, 1] [1], got {value!r}")
    c = ModelConstants.from_params(p)
    h = p.hydraulic
    u = (pedal_frac, sigma_frac)
    w_e = engine.no_load_speed(pedal_frac, p.engine, p.governor)
    dp = c.resistance / ((1.0 - h.motor_torque_loss) * h.motor_displacement)
    w_m = max(hydraulics.pump_flow(sigma_frac, w_e, h) - c.leakage * dp, 0.0) / h.motor_displacement
    x = np.array([w_e, c.resistance, sigma_frac, dp, w_m])

    def f(x: np.ndarray) -> np.ndarray:
        return np.array(derivatives(0.0, tuple(x), u, c, 1))

    free = [1, 2, 3, 4] if p.engine.bench_mode == 1 else [0, 1, 2, 3, 4]  # held: w_e fixed
    for _ in range(50):
        step = np.linalg.solve(_jacobian(f, x, free, 1e-7)[free], -f(x)[free])
        x[free] = x[free] + step
        if np.all(np.abs(step) <= 1e-12 * _STATE_SCALE[free]):
            break
    if not (x[4] > 0.0 and x[0] > p.engine.stall_speed and 0.0 < x[3] < h.relief_pressure):
        raise PlantError(
            f"no moving equilibrium at pedal {pedal_frac!r}, sigma {sigma_frac!r}: "
            f"w_e {x[0]!r} rad/s, dp {x[3]!r} Pa, w_m {x[4]!r} rad/s"
        )
    return [float(v) for v in x]


def linearize(
    p: PlantParams,
    x_op: list[float],
    u_op: tuple[float, float],
    hold_engine_speed: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return (A, B, C, D) of the moving model by central differences.

    Input sigma_cmd, output eps = w_m / (i w_e).

    Parameters
    ----------
    p : PlantParams
    x_op : list of 5 float
        Operating state (w_e, T_e, sigma, dp, w_m), SI.
    u_op : tuple of 2 float
        (pedal, sigma_cmd) [1].
    hold_engine_speed : bool
        True: states (sigma, dp, w_m) with w_e held, as G1 assumes; False: all five.

    Returns
    -------
    tuple of ndarray
        A (n, n), B (n, 1), C (1, n), D (1, 1).
    """
    c = ModelConstants.from_params(p)
    idx = [2, 3, 4] if hold_engine_speed else [0, 1, 2, 3, 4]
    x0 = np.asarray(x_op, dtype=float)

    def f(x: np.ndarray, u: tuple[float, float]) -> np.ndarray:
        return np.array(derivatives(0.0, tuple(x), u, c, 1))[idx]

    n = len(idx)
    a_mat = _jacobian(lambda x: f(x, u_op), x0, idx, 1e-6)
    du = 1e-6
    b_vec = (f(x0, (u_op[0], u_op[1] + du)) - f(x0, (u_op[0], u_op[1] - du))) / (2.0 * du)
    i = p.driveline.gear_ratio
    w_e, w_m = x0[0], x0[4]
    c_full = np.zeros(5)
    c_full[4] = 1.0 / (i * w_e)
    c_full[0] = -w_m / (i * w_e**2)
    return a_mat, b_vec.reshape(n, 1), c_full[idx].reshape(1, n), np.zeros((1, 1))


def _poles_gain(den: np.ndarray, num0: float) -> tuple[np.ndarray, float]:
    poles = np.roots(den)
    return poles[np.argsort(poles.imag)], num0 / den[-1]


def compare_with_eq9(p: PlantParams) -> dict[str, object]:
    """Return the analytic G(s) next to eq. 9.

    Coefficients, poles, w_n, zeta and DC gain of both. Relative errors are
    ``model / eq9 - 1``; pole errors are |p - p_eq9| / |p_eq9|.

    Parameters
    ----------
    p : PlantParams

    Returns
    -------
    dict
        ``den``, ``den_eq9``, ``den_rel_err`` (lists), ``poles``, ``poles_eq9`` [1/s],
        ``pole_rel_err``, ``dc_gain``, ``dc_gain_eq9``, ``dc_gain_rel_err`` [1],
        ``omega_n``, ``omega_n_eq9`` [rad/s], ``zeta``, ``zeta_eq9`` [1].
    """
    num, den = analytic_transfer(p)
    ref = np.asarray(EQ9_DENOMINATOR)
    poles, gain = _poles_gain(den, float(num[0]))
    ref_poles, _ = _poles_gain(ref, EQ9_GAIN)
    pole_err = [float(abs(a - b) / abs(b)) for a, b in zip(poles, ref_poles, strict=True)]
    pair = poles[np.argmax(poles.imag)]
    ref_pair = ref_poles[np.argmax(ref_poles.imag)]
    return {
        "den": [float(v) for v in den],
        "den_eq9": [float(v) for v in ref],
        "den_rel_err": [float(a / b - 1.0) for a, b in zip(den, ref, strict=True)],
        "poles": [complex(v) for v in poles],
        "poles_eq9": [complex(v) for v in ref_poles],
        "pole_rel_err": pole_err,
        "dc_gain": gain,
        "dc_gain_eq9": EQ9_GAIN,
        "dc_gain_rel_err": gain / EQ9_GAIN - 1.0,
        "omega_n": abs(pair),
        "omega_n_eq9": abs(ref_pair),
        "zeta": -pair.real / abs(pair),
        "zeta_eq9": -ref_pair.real / abs(ref_pair),
    }


def eq9_comparison_table(p: PlantParams) -> str:
    """Return the model vs eq. 9 comparison as a Markdown table.

    docs/plant.md section 4 holds this text (a test checks it).

    Parameters
    ----------
    p : PlantParams

    Returns
    -------
    str
        Markdown table, one row per coefficient, pole, w_n, zeta and DC gain.
    """
    r = compare_with_eq9(p)
    if not all(math.isfinite(v) for v in r["den"]):
        raise PlantError("analytic transfer function is not finite")
    rows = ["| quantity | model | eq. 9 | model / eq. 9 - 1 |", "|---|---|---|---|"]
    for k, name in enumerate(("s^3", "s^2", "s^1")):
        rows.append(
            f"| den. coefficient {name} | {r['den'][k]:.5g} | {r['den_eq9'][k]:.5g} | "
            f"{100 * r['den_rel_err'][k]:+.2f} % |"
        )
    for k, (a, b) in enumerate(zip(r["poles"], r["poles_eq9"], strict=True)):
        rows.append(
            f"| pole {k + 1} [1/s] | {a.real:.3f}{a.imag:+.3f}j | {b.real:.3f}{b.imag:+.3f}j | "
            f"{100 * r['pole_rel_err'][k]:.2f} % (distance / abs) |"
        )
    for key, name in (
        ("omega_n", "omega_n [rad/s]"),
        ("zeta", "zeta [1]"),
        ("dc_gain", "DC gain [1]"),
    ):
        a, b = r[key], r[key + "_eq9"]
        rows.append(f"| {name} | {a:.4g} | {b:.4g} | {100 * (a / b - 1):+.2f} % |")
    return "\n".join(rows)
