"""Explain-a-cell: one state's update at one moment, as named numbers and readable lines.

An explanation is a plain dict that a page renders without knowing the algorithm:

- ``heading`` and ``equation``: the method, where it is in the run, and its update rule;
- ``context``: where the numbers come from (gamma, which V the backup read);
- ``table``: ``{"columns": [...], "rows": [[...], ...], "best": [row, ...]}`` or None
  (a Bellman backup's outcomes);
- ``lines``: ``[{"name", "expression", "value"}]``, each a term of the update, built term by
  term (target, error, step size, new value);
- ``value``: ``{"name", "value"}``, the update's result, and ``shown``: what the frame shows;
- ``numbers``: the same terms as a flat dict of floats, for scripts.

The families compute them (``rl_core.dp.explain``, ``rl_core.modelfree.explain``; an algorithm's
``Algorithm.explain``); this module holds the formatting they share.
"""

from __future__ import annotations

import math


def state_title(mdp, s: int) -> str:
    """State ``s`` for an explanation's heading: the book's number first where the view
    numbers the cells as the book does (Example 4.1's "5 (1, 1)"), else its name."""
    numbers = (mdp.view_options or {}).get("cell_numbers") or []
    number = numbers[s] if s < len(numbers) else ""
    return f"{number} {mdp.state_name(s)}" if number else mdp.state_name(s)


def count(n: int, noun: str) -> str:
    """``n`` things for a sentence: "1 episode", "2,000 episodes"."""
    return f"{n:,} {noun}" + ("" if n == 1 else "s")


SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def power(x: float, digits: int = 4) -> str:
    """``x`` as the book writes a power of ten: 9.49 × 10⁻⁷ (``digits`` significant digits,
    trailing zeros dropped), 10⁻⁶ for an exact power, −2 × 10⁻⁵, 10⁶."""
    mantissa, _, exponent = f"{x:.{digits - 1}e}".partition("e")
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    ten = "10" + str(int(exponent)).translate(SUPERSCRIPT)
    if mantissa.lstrip("-") == "1":
        return mantissa[:-1].replace("-", "\u2212") + ten
    return f"{mantissa} × {ten}".replace("-", "\u2212")


def fmt(x: float | None, digits: int = 4) -> str:
    """A number for a sentence: 4 significant digits, a power of ten (9.49 × 10⁻⁷) from a
    million up and below 0.0001."""
    if x is None:
        return "—"
    x = float(x)
    if not math.isfinite(x):
        return "−∞" if x < 0 else "∞"
    if x != 0 and (abs(x) >= 1e6 or abs(x) < 1e-4):
        return power(x, digits)
    text = f"{x:.{digits}g}"
    if "e" in text:  # 12345 at 4 digits: write it out
        text = f"{round(x):d}"
    return text.replace("-", "\u2212")


def paren(x: float) -> str:
    """``x`` as a factor: negative numbers in parentheses."""
    return f"({fmt(x)})" if x < 0 else fmt(x)


def fixed(x: float, places: int) -> str:
    """``x`` to ``places`` decimals, with thousands separators and the minus sign U+2212; a
    number that is exactly what fewer digits say (R = −1, γ = 0.9) is written short, so
    "−5.3010" is a rounded value and "−7" an exact one."""
    x = float(x)
    text = f"{x:,.{places}f}"
    if "." in text and abs(x - round(x, places)) <= 1e-12 * max(1.0, abs(x)):
        text = text.rstrip("0").rstrip(".")
    if text.lstrip("-").strip("0.,") == "":
        text = "0"
    return text.replace("-", "\u2212")


def agreeing(checks, *, digits: int = 4, most: int = 12) -> int:
    """The decimals at which every check reads visibly right: for each ``(compute, inputs,
    result)``, the inputs as shown, put through ``compute``, give the result as shown to its
    last digit.

    At least enough decimals for ``digits`` significant digits of each result (of its largest
    input when the result is 0), so −7.0000967 − (−7) is not shown as −7 − (−7) = −9.7e−05.
    """
    places = 0
    for _, inputs, result in checks:
        scale = abs(result) or max((abs(x) for x in inputs), default=0.0)
        if scale:
            places = max(places, digits - 1 - math.floor(math.log10(scale)))
    for d in range(min(places, most), most + 1):
        tol = 0.5 * 10.0 ** -d * (1 + 1e-9)
        if all(abs(compute(*[round(x, d) for x in inputs]) - round(result, d)) <= tol
               for compute, inputs, result in checks):
            return d
    return most
