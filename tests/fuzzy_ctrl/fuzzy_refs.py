"""Reference fuzzy implementations (scikit-fuzzy, pyfuzzylite, C++ fuzzylite)."""

import shutil
import subprocess

import numpy as np
import pytest

from fuzzy_ctrl import MamdaniFis


def skfuzzy_evaluate(fis: MamdaniFis, *x: np.ndarray, n_out: int = 20001) -> np.ndarray:
    """Mamdani inference written with scikit-fuzzy primitives (reference)."""
    fuzz = pytest.importorskip("skfuzzy")

    def mf(term, u):
        return (
            fuzz.trimf(u, list(term.params))
            if term.kind == "trimf"
            else fuzz.trapmf(u, list(term.params))
        )

    y = np.linspace(*fis.output.range, n_out)
    out_mf = [mf(t, y) for t in fis.output.terms]
    result = []
    for point in zip(*(np.ravel(v) for v in x), strict=True):
        agg = np.zeros_like(y)
        for rule in fis.rules:
            degrees = []
            for var, value, code in zip(fis.inputs, point, rule.antecedent, strict=True):
                if code:
                    grid = np.linspace(*var.range, 4001)
                    mu = fuzz.interp_membership(grid, mf(var.terms[abs(code) - 1], grid), value)
                    degrees.append(1.0 - mu if code < 0 else mu)
            strength = min(degrees) if rule.connective == "and" else max(degrees)
            clipped = np.fmin(rule.weight * strength, out_mf[rule.consequent - 1])
            agg = np.fmax(agg, clipped)
        result.append(fuzz.defuzz(y, agg, "centroid"))
    return np.array(result).reshape(np.shape(x[0]))


def skfuzzy_control_system(fis: MamdaniFis, n_points: int = 601):
    """Build the same system with scikit-fuzzy's control API (reference).

    Returns a ``skfuzzy.control.ControlSystemSimulation`` (no cache, inputs clipped to
    their ranges as ours are). Every universe has ``n_points`` points: 601 puts the
    corners of the paper's evenly spaced sets (steps of 1/6 and 1/4 of a range) on the
    grid, so the memberships are exact and only the centroid is sampled (2e-5 from our
    exact centroid on the rate FIS; its time hardly depends on ``n_points``).
    """
    fuzz = pytest.importorskip("skfuzzy")
    from skfuzzy import control as ctrl

    def universe(var):
        return np.linspace(*var.range, n_points)

    def add_terms(node, var):
        for t in var.terms:
            shape = fuzz.trimf if t.kind == "trimf" else fuzz.trapmf
            node[t.name] = shape(node.universe, list(t.params))
        return node

    inputs = [add_terms(ctrl.Antecedent(universe(v), v.name), v) for v in fis.inputs]
    out = add_terms(ctrl.Consequent(universe(fis.output), fis.output.name), fis.output)
    rules = []
    for r in fis.rules:
        clauses = [
            ~node[v.terms[abs(c) - 1].name] if c < 0 else node[v.terms[abs(c) - 1].name]
            for node, v, c in zip(inputs, fis.inputs, r.antecedent, strict=True)
            if c
        ]
        antecedent = clauses[0]
        for clause in clauses[1:]:
            antecedent = antecedent & clause if r.connective == "and" else antecedent | clause
        rules.append(ctrl.Rule(antecedent, out[fis.output.terms[r.consequent - 1].name] % r.weight))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), clip_to_bounds=True, cache=False)


def skfuzzy_control_evaluate(sim, fis: MamdaniFis, *x: np.ndarray) -> np.ndarray:
    """Evaluate a :func:`skfuzzy_control_system` point by point."""
    result = []
    for point in zip(*(np.ravel(v) for v in x), strict=True):
        for var, value in zip(fis.inputs, point, strict=True):
            sim.input[var.name] = float(value)
        sim.compute()
        result.append(sim.output[fis.output.name])
    return np.array(result).reshape(np.shape(x[0]))


def pyfuzzylite_engine(fis: MamdaniFis, resolution: int = 1000):
    """Build the same system with the pyfuzzylite API (reference)."""
    fl = pytest.importorskip("fuzzylite")

    def term(t):
        return (
            fl.Triangle(t.name, *t.params) if t.kind == "trimf" else fl.Trapezoid(t.name, *t.params)
        )

    engine = fl.Engine(name=fis.name)
    engine.input_variables = [
        fl.InputVariable(
            v.name, minimum=v.range[0], maximum=v.range[1], terms=[term(t) for t in v.terms]
        )
        for v in fis.inputs
    ]
    out = fis.output
    engine.output_variables = [
        fl.OutputVariable(
            out.name,
            minimum=out.range[0],
            maximum=out.range[1],
            terms=[term(t) for t in out.terms],
            aggregation=fl.Maximum(),
            defuzzifier=fl.Centroid(resolution),
            default_value=0.5 * sum(out.range),
        )
    ]
    rules = []
    for r in fis.rules:
        clauses = [
            f"{v.name} is {'not ' if c < 0 else ''}{v.terms[abs(c) - 1].name}"
            for v, c in zip(fis.inputs, r.antecedent, strict=True)
            if c
        ]
        text = f"if {f' {r.connective} '.join(clauses)} then {out.name} is "
        text += f"{out.terms[r.consequent - 1].name} with {r.weight}"
        rules.append(fl.Rule.create(text))
    engine.rule_blocks = [
        fl.RuleBlock(
            "rules",
            rules=rules,
            conjunction=fl.Minimum(),
            disjunction=fl.Maximum(),
            implication=fl.Minimum(),
            activation=fl.General(),
        )
    ]
    engine.restart()
    for r in rules:
        r.load(engine)
    return engine


def pyfuzzylite_evaluate(engine, fis: MamdaniFis, *x: np.ndarray) -> np.ndarray:
    """Evaluate point by point (pyfuzzylite 7 is scalar)."""
    result = []
    for point in zip(*(np.ravel(v) for v in x), strict=True):
        for var, value in zip(fis.inputs, point, strict=True):
            engine.input_variable(var.name).value = float(value)
        engine.process()
        result.append(engine.output_variable(fis.output.name).value)
    return np.array(result).reshape(np.shape(x[0]))


def cpp_fuzzylite_evaluate(path, fmt: str, names, x, tmp_path) -> np.ndarray:
    """Import a .fis/.fcl file with the C++ fuzzylite CLI and evaluate it."""
    exe = shutil.which("fuzzylite")
    if exe is None:
        pytest.skip("C++ fuzzylite CLI not installed (apt-get install fuzzylite)")
    fll = tmp_path / "engine.fll"
    subprocess.run(
        [exe, "-i", str(path), "-if", fmt, "-o", str(fll), "-of", "fll", "-decimals", "15"],
        check=True,
        capture_output=True,
    )
    text = fll.read_text().replace("Centroid 100\n", "Centroid 50000\n")
    if "Centroid 50000" not in text:
        pytest.fail("unexpected defuzzifier line in fuzzylite's FLL export")
    fll.write_text(text)
    data = tmp_path / "in.fld"
    rows = [" ".join(names)] + [
        " ".join(f"{v:.12g}" for v in p) for p in zip(*(np.ravel(v) for v in x), strict=True)
    ]
    data.write_text("\n".join(rows) + "\n")
    out = tmp_path / "out.fld"
    subprocess.run(
        [
            exe,
            "-i",
            str(fll),
            "-if",
            "fll",
            "-o",
            str(out),
            "-of",
            "fld",
            "-d",
            str(data),
            "-decimals",
            "9",
            "-dheader",
            "false",
            "-dinputs",
            "false",
        ],
        check=True,
        capture_output=True,
    )
    return np.array([float(v) for v in out.read_text().split()]).reshape(np.shape(x[0]))
