"""Fuzzy rules, their text form and the two-input rule table."""

import re
from dataclasses import dataclass

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.mf import LinguisticVariable

__all__ = ["Rule", "format_rule", "parse_rule", "rules_from_table"]


@dataclass(frozen=True)
class Rule:
    """One Mamdani rule, coded as in MATLAB's ``.fis`` ``[Rules]`` section.

    Parameters
    ----------
    antecedent : tuple of int
        One entry per input: the 1-based term index, its negative for NOT,
        0 when the input does not appear in the rule.
    consequent : int
        1-based index of the output term (> 0).
    weight : float within [0, 1]
        Multiplies the firing strength.
    connective : {"and", "or"}
        How the antecedent clauses combine (AND = min, OR = max).
    """

    antecedent: tuple[int, ...]
    consequent: int
    weight: float = 1.0
    connective: str = "and"

    def __post_init__(self) -> None:
        object.__setattr__(self, "antecedent", tuple(int(v) for v in self.antecedent))
        if not any(self.antecedent):
            raise ControllerError(
                f"rule antecedent needs at least one clause, got {self.antecedent}"
            )
        if int(self.consequent) < 1:
            raise ControllerError(
                f"rule consequent must be a 1-based term index >= 1, got {self.consequent}"
            )
        if not 0.0 <= float(self.weight) <= 1.0:
            raise ControllerError(f"rule weight must be within [0, 1], got {self.weight}")
        if self.connective not in ("and", "or"):
            raise ControllerError(f"rule connective must be 'and' or 'or', got {self.connective!r}")


def parse_rule(
    text: str, inputs: tuple[LinguisticVariable, ...], output: LinguisticVariable
) -> Rule:
    """Parse ``"if I is VS and E is not S then U is M [with 0.5]"``.

    Parameters
    ----------
    text : str
        Rule text; keywords are case-insensitive; one connective per rule.
    inputs : tuple of LinguisticVariable
    output : LinguisticVariable

    Returns
    -------
    Rule
    """
    m = re.fullmatch(
        r"\s*if\s+(?P<ante>.+?)\s+then\s+(?P<out>\w+)\s+is\s+(?P<term>\w+)"
        r"(?:\s+with\s+(?P<w>[-+0-9.eE]+))?\s*;?\s*",
        text,
        flags=re.IGNORECASE,
    )
    if m is None:
        raise ControllerError(
            f"rule must read 'if <clauses> then <output> is <term>', got {text!r}"
        )
    if m["out"] != output.name:
        raise ControllerError(f"rule output must be {output.name!r}, got {m['out']!r}")
    ante = m["ante"]
    words = {w.lower() for w in re.findall(r"\b(and|or)\b", ante, flags=re.IGNORECASE)}
    if len(words) > 1:
        raise ControllerError(f"rule mixes 'and' and 'or': {text!r}")
    connective = words.pop() if words else "and"
    codes = [0] * len(inputs)
    names = [v.name for v in inputs]
    for clause in re.split(r"\s+(?:and|or)\s+", ante, flags=re.IGNORECASE):
        c = re.fullmatch(r"(\w+)\s+is\s+(not\s+)?(\w+)", clause.strip(), flags=re.IGNORECASE)
        if c is None or c[1] not in names:
            raise ControllerError(
                f"rule clause must read '<input> is [not] <term>' with input in {names}, "
                f"got {clause!r}"
            )
        k = names.index(c[1])
        index = inputs[k].term_index(c[3]) + 1
        codes[k] = -index if c[2] else index
    weight = float(m["w"]) if m["w"] else 1.0
    return Rule(tuple(codes), output.term_index(m["term"]) + 1, weight, connective)


def format_rule(
    rule: Rule, inputs: tuple[LinguisticVariable, ...], output: LinguisticVariable
) -> str:
    """Return the text form of a rule.

    The inverse of :func:`parse_rule`.

    Parameters
    ----------
    rule : Rule
    inputs : tuple of LinguisticVariable
    output : LinguisticVariable

    Returns
    -------
    str
        ``"if I is VS and E is S then U is VS [with w]"``.
    """
    clauses = []
    for var, code in zip(inputs, rule.antecedent, strict=True):
        if code:
            neg = "not " if code < 0 else ""
            clauses.append(f"{var.name} is {neg}{var.terms[abs(code) - 1].name}")
    text = f"if {f' {rule.connective} '.join(clauses)} then {output.name} is "
    text += output.terms[rule.consequent - 1].name
    if rule.weight != 1.0:
        text += f" with {rule.weight:g}"
    return text


def rules_from_table(
    table: tuple[tuple[str, ...], ...],
    rows: LinguisticVariable,
    columns: LinguisticVariable,
    output: LinguisticVariable,
) -> tuple[Rule, ...]:
    """Expand a two-input rule table into AND rules.

    Parameters
    ----------
    table : tuple of tuple of str
        ``table[r][c]`` is the output term for row term ``r`` of the first input
        and column term ``c`` of the second.
    rows, columns, output : LinguisticVariable

    Returns
    -------
    tuple of Rule
        Row-major order.
    """
    if len(table) != len(rows.terms) or any(len(r) != len(columns.terms) for r in table):
        raise ControllerError(
            f"rule table must be {len(rows.terms)} x {len(columns.terms)}, "
            f"got {len(table)} rows of lengths {[len(r) for r in table]}"
        )
    return tuple(
        Rule((i + 1, j + 1), output.term_index(label) + 1)
        for i, row in enumerate(table)
        for j, label in enumerate(row)
    )
