"""Tiny pythonfmu FMUs with analytic results, built into a temporary folder for tests."""

from pathlib import Path

__all__ = ["TOY_SOURCES", "build_toys"]

_HEADER = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, Integer, Boolean
from pythonfmu.enums import Fmi2Status


def _no_feedthrough(root, names=None):
    for unknown in root.iter("Unknown"):
        unknown.set("dependencies", "")
    return root


_DISCRETE = Fmi2Variability.discrete


def _par(name):
    return dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
"""

TOY_SOURCES = {
    "cosimtoy_step": _HEADER
    + '''
class CosimToyStep(Fmi2Slave):
    """y = value once t + h >= t_step (a step source)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.value = 1.0
        self.t_step = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("value", **_par("value")))
        self.register_variable(Real("t_step", **_par("t_step")))

    def exit_initialization_mode(self):
        self.y = self.value if self.t_step <= 0.0 else 0.0

    def do_step(self, t, h):
        self.y = self.value if t + h >= self.t_step - 1e-12 else 0.0
        return True

    def to_xml(self, model_options=dict()):
        return _no_feedthrough(super().to_xml(model_options))
''',
    "cosimtoy_integrator": _HEADER
    + '''
class CosimToyIntegrator(Fmi2Slave):
    """Forward Euler y += h * (u + v); counts its steps."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.v = 0.0
        self.y = 0.0
        self.y0 = 0.0
        self.steps = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("v", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(
            Integer("steps", causality=Fmi2Causality.output, variability=_DISCRETE)
        )
        self.register_variable(Real("y0", **_par("y0")))

    def exit_initialization_mode(self):
        self.y = self.y0

    def do_step(self, t, h):
        self.y += h * (self.u + self.v)
        self.steps += 1
        return True

    def to_xml(self, model_options=dict()):
        return _no_feedthrough(super().to_xml(model_options))
''',
    "cosimtoy_gain": _HEADER
    + '''
class CosimToyGain(Fmi2Slave):
    """y = k * u with direct feedthrough (dependencies not declared: all inputs)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.k = 1.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(
            Real("y", causality=Fmi2Causality.output, getter=lambda: self.k * self.u)
        )
        self.register_variable(Real("k", **_par("k")))

    def do_step(self, t, h):
        return True
''',
    "cosimtoy_sampler": _HEADER
    + '''
class CosimToySampler(Fmi2Slave):
    """y = the input u as set before the step (no feedthrough); flag is Boolean."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.flag = False
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(
            Boolean("flag", causality=Fmi2Causality.output, variability=_DISCRETE)
        )

    def do_step(self, t, h):
        self.y = self.u
        self.flag = self.u > 0.5
        return True

    def to_xml(self, model_options=dict()):
        return _no_feedthrough(super().to_xml(model_options))
''',
    "cosimtoy_nan": _HEADER
    + '''
class CosimToyNan(Fmi2Slave):
    """y = 0, then nan from the step that ends at or after t_nan (a broken sensor)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.t_nan = 0.5
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("t_nan", **_par("t_nan")))

    def do_step(self, t, h):
        self.y = float("nan") if t + h >= self.t_nan - 1e-12 else 0.0
        return True

    def to_xml(self, model_options=dict()):
        return _no_feedthrough(super().to_xml(model_options))
''',
    "cosimtoy_fail": _HEADER
    + '''
class CosimToyFail(Fmi2Slave):
    """Fails (logs an error, raises) once t >= t_fail."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.t_fail = 0.25
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("t_fail", **_par("t_fail")))

    def do_step(self, t, h):
        if t >= self.t_fail - 1e-12:
            self.log(f"overheated at t={t:.3f}", Fmi2Status.error)
            raise ValueError("toy failure")
        self.y = t + h
        return True

    def to_xml(self, model_options=dict()):
        return _no_feedthrough(super().to_xml(model_options))
''',
}


def build_toys(out_dir: Path) -> dict[str, Path]:
    """Build every toy FMU into ``out_dir``; return {model identifier: path}.

    Their wrapper binaries are patched as the project's FMUs are (fmus/wrapper_patch.py),
    so the test process exits normally.
    """
    from pythonfmu import FmuBuilder

    from fmus.wrapper_patch import patch_fmu

    src_dir = out_dir / "src"
    src_dir.mkdir(parents=True, exist_ok=True)
    built = {}
    for module, text in TOY_SOURCES.items():
        script = src_dir / f"{module}.py"
        script.write_text(text)
        path = Path(FmuBuilder.build_FMU(script, dest=out_dir))
        patch_fmu(path)
        built[path.stem] = path
    return built
