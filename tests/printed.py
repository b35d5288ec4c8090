"""Documented output against recomputed output, to the digits printed.

A figure in the docs is a value rounded to half a unit of its last printed digit. Another
CPU rounds the value's last bits differently, and when the value sits on a rounding boundary
(the README's ``6.4907e-04`` is 6.490752e-04 here) its figure moves by one unit. So a
decimal figure (a number with a decimal point, e.g. ``97.54``, ``+3.5``, ``6.4907e-04``)
matches when the two printings are at most one unit of their last digit apart: values
that differ by more than one unit show. Everything else matches exactly: integers, words,
signs of the text, and the layout except the width of runs of spaces, which a figure one
character longer or shorter changes in an aligned table.
"""

import re

__all__ = ["FIGURE", "assert_printed_in", "one_unit"]

FIGURE = re.compile(r"(?<![\w.])[-+]?\d+\.(\d+)(?:e([-+]?\d+))?(?![.\d])")
"""A decimal figure: group 1 its decimals, group 2 its exponent."""


def one_unit(figure: str) -> float:
    """Return one unit of the last digit of a decimal figure, e.g. 1e-8 for 6.4907e-04."""
    match = FIGURE.fullmatch(figure)
    if match is None:
        raise ValueError(f"not a decimal figure: {figure!r}")
    return 10.0 ** (int(match.group(2) or 0) - len(match.group(1)))


def _pattern(computed: str) -> re.Pattern:
    """Return a regex of `computed`: decimal figures free in their format, spaces widened."""
    parts, end = [], 0
    for match in FIGURE.finditer(computed):
        exponent = r"e[-+]?\d+" if match.group(2) else ""
        figure = rf"(?<![\w.])([-+]?\d+\.\d{{{len(match.group(1))}}}{exponent})(?![.\d])"
        parts += [_text(computed[end : match.start()]), figure]
        end = match.end()
    parts.append(_text(computed[end:]))
    return re.compile("".join(parts))


def _text(text: str) -> str:
    """Return a regex of `text` exactly, but a run of spaces of any width."""
    return " +".join(re.escape(piece) for piece in re.split(r" +", text))


def assert_printed_in(computed: str, document: str, where: str) -> None:
    """Fail unless `document` holds `computed`, decimal figures within one unit.

    Parameters
    ----------
    computed : str
        The text the code prints now.
    document : str
        The text of the documentation page.
    where : str
        The page's name, for the message.
    """
    ours = [m.group(0) for m in FIGURE.finditer(computed)]
    closest = None
    for found in _pattern(computed).finditer(document):
        off = [
            f"{theirs} where the code prints {figure}"
            for figure, theirs in zip(ours, found.groups(), strict=True)
            if abs(float(figure) - float(theirs)) > 1.001 * max(map(one_unit, (figure, theirs)))
        ]
        if not off:
            return
        closest = off if closest is None or len(off) < len(closest) else closest
    if closest:
        raise AssertionError(
            f"{where} prints {'; '.join(closest)} (more than one unit of the last digit "
            f"apart) in:\n{computed}"
        )
    raise AssertionError(f"{where} does not hold (figures to one unit):\n{computed}")
