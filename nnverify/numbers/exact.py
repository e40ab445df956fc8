"""Exact numbers: parsing (SPEC section 1) and conversions between representations.

nnverify holds an exact coordinate in one of two forms:

* a rational, as :class:`flint.fmpq` (fast exact rationals; the bulk of the exact geometry);
* an algebraic or other real constant, as a :class:`sympy.Expr` (e.g. ``sqrt(3)/2``).

A JSON number means the exact decimal it spells (``0.1`` is 1/10), a string is parsed exactly
with sympy and must evaluate to a real constant.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction
from typing import Any, Union

import flint

from nnverify.tolerances import EVALF_IMAG_ATOL
from nnverify.errors import InvalidInput

__all__ = [
    "ExactNumber",
    "JsonDecimal",
    "fmpq_from_float",
    "is_rational",
    "parse_coordinate",
    "to_float",
    "to_fmpq",
    "to_sympy",
]

ExactNumber = Union[flint.fmpq, Any]  # Any: a sympy.Expr (sympy is imported lazily)


class JsonDecimal(str):
    """The literal text of a JSON number, kept so that ``0.1`` can mean exactly 1/10."""


_ALLOWED_NAMES = {
    "sqrt", "cbrt", "root", "pi", "E", "exp", "log", "ln",
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
    "Rational", "Integer", "Abs", "abs", "Min", "Max", "floor", "ceiling",
    "e",
}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")
# decimal and scientific literals ("2.5", "1e5", ".5E-3"), removed before names are checked
_NUMBER_LITERAL = re.compile(r"(?<![A-Za-z_0-9.])(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
# coordinates must be representable by the float guides of the exact geometry
_MAX_MAGNITUDE = flint.fmpq(2) ** 256  # squared norms and polar points stay far inside binary64
_MIN_MAGNITUDE = 1 / _MAX_MAGNITUDE
_SAFE_CHARS = re.compile(r"^[0-9A-Za-z_+\-*/^().,\s]*$")


def _sympy():
    import sympy

    return sympy


def fmpq_from_float(x: float) -> flint.fmpq:
    """Return the exact binary value of the float ``x`` as a rational."""
    if not math.isfinite(x):
        raise InvalidInput(f"{x!r} is not a finite number")
    n, d = float(x).as_integer_ratio()
    return flint.fmpq(n, d)


def _decimal_to_fmpq(text: str) -> flint.fmpq:
    fr = Fraction(text)
    return flint.fmpq(fr.numerator, fr.denominator)


def parse_coordinate(value: object, *, where: str) -> ExactNumber:
    """Parse one coordinate of an action-set or system file exactly.

    Parameters
    ----------
    value
        A :class:`JsonDecimal` (JSON number text), an ``int`` or a string expression.
    where
        Location used in error messages, e.g. ``"actions.json: actions[3][1]"``.

    Returns
    -------
    flint.fmpq or sympy.Expr
        An ``fmpq`` whenever the value is rational (also for strings such as ``"1/3"`` or
        ``"cos(2*pi/3)"``), otherwise a real, constant sympy expression.

    Raises
    ------
    InvalidInput
        For NaN, infinities, booleans, null, non-constant, non-real or unparsable values,
        and for non-zero magnitudes outside 2^-256 .. 2^256.
    """
    parsed = _parse_coordinate(value, where=where)
    _check_magnitude(parsed, where=where, text=json_repr(value) if isinstance(value, JsonDecimal) or not isinstance(value, str) else repr(value))
    return parsed


def _check_magnitude(value: ExactNumber, *, where: str, text: str) -> None:
    if isinstance(value, flint.fmpq):
        mag = abs(value)
        if value != 0 and not (_MIN_MAGNITUDE <= mag <= _MAX_MAGNITUDE):
            raise InvalidInput(
                f"{where}: {text} is outside the supported magnitude range "
                "2^-256 .. 2^256 (rescale the problem)"
            )
        return
    approx = abs(complex(_sympy().N(value, 30)))
    if approx != 0 and not (2.0**-256 <= approx <= 2.0**256):
        raise InvalidInput(f"{where}: {text} is outside the supported magnitude range 2^-256 .. 2^256")


def _parse_coordinate(value: object, *, where: str) -> ExactNumber:
    """Parse one coordinate without the magnitude check (see :func:`parse_coordinate`)."""
    if isinstance(value, bool) or value is None:
        raise InvalidInput(f"{where}: {json_repr(value)} is not a number (booleans and null are not coordinates)")
    if isinstance(value, JsonDecimal):
        return _decimal_to_fmpq(str(value))
    if isinstance(value, int):
        return flint.fmpq(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InvalidInput(f"{where}: {value!r} is not a finite number")
        return fmpq_from_float(value)
    if isinstance(value, flint.fmpq):
        return value
    if isinstance(value, Fraction):
        return flint.fmpq(value.numerator, value.denominator)
    if isinstance(value, str):
        return _parse_string(value, where=where)
    sp = _sympy()
    if isinstance(value, sp.Basic):
        return _normalise_sympy(value, where=where, text=str(value))
    raise InvalidInput(f"{where}: {json_repr(value)} is not a number or a numeric string")


def json_repr(value: object) -> str:
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, JsonDecimal):  # a JSON number: show its literal text, not a quoted str
        return str(value)
    return repr(value)


def _parse_string(text: str, *, where: str) -> ExactNumber:
    s = text.strip()
    if not s:
        raise InvalidInput(f"{where}: the empty string is not a number")
    lowered = s.lower()
    if lowered in {"nan", "inf", "+inf", "-inf", "infinity", "-infinity", "oo", "-oo", "zoo"}:
        raise InvalidInput(f"{where}: {text!r} is not a finite real number")
    if not _SAFE_CHARS.match(s):
        raise InvalidInput(f"{where}: cannot parse {text!r} as a number (unexpected characters)")
    for name in _IDENT.findall(_NUMBER_LITERAL.sub(" ", s)):
        if name not in _ALLOWED_NAMES:
            raise InvalidInput(
                f"{where}: {text!r} is not a real constant (unknown name {name!r}; "
                "allowed are numbers, +-*/^, sqrt, pi, E, exp, log, trigonometric functions)"
            )
    try:
        # a plain decimal string is exact, like a JSON number
        return _decimal_to_fmpq(s)
    except (ValueError, ZeroDivisionError):
        pass
    sp = _sympy()
    try:
        expr = sp.sympify(s.replace("^", "**"), rational=True, locals={"e": sp.E, "ln": sp.log})
    except (sp.SympifyError, SyntaxError, TypeError, ValueError, ZeroDivisionError, AttributeError):
        raise InvalidInput(f"{where}: cannot parse {text!r} as a number") from None
    return _normalise_sympy(expr, where=where, text=text)


def _normalise_sympy(expr, *, where: str, text: str) -> ExactNumber:
    sp = _sympy()
    if not isinstance(expr, sp.Expr):
        raise InvalidInput(f"{where}: {text!r} is not a number")
    if expr.free_symbols:
        raise InvalidInput(f"{where}: {text!r} is not a constant (it contains {sorted(map(str, expr.free_symbols))})")
    if expr.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise InvalidInput(f"{where}: {text!r} is not a finite real number")
    if expr.is_Rational:
        return flint.fmpq(int(expr.p), int(expr.q))
    try:
        val = complex(expr.evalf(30))
    except (TypeError, ValueError):
        raise InvalidInput(f"{where}: {text!r} does not evaluate to a number") from None
    if not (math.isfinite(val.real) and math.isfinite(val.imag)):
        raise InvalidInput(f"{where}: {text!r} is not a finite real number")
    if expr.is_real is False or (expr.is_real is None and abs(val.imag) > EVALF_IMAG_ATOL):
        raise InvalidInput(f"{where}: {text!r} is not real")
    if expr.is_real is None:
        # e.g. an expression sympy cannot classify; accept only when its imaginary part is
        # provably zero
        if sp.simplify(sp.im(expr)) != 0:
            raise InvalidInput(f"{where}: {text!r} is not provably real")
    return expr


def is_rational(x: object) -> bool:
    """True when ``x`` is held as an exact rational (``fmpq``, ``int`` or ``Fraction``)."""
    return isinstance(x, (flint.fmpq, int, Fraction)) and not isinstance(x, bool)


def to_fmpq(x: object) -> flint.fmpq:
    """Convert an exact rational (fmpq, int, Fraction, sympy Rational) to ``fmpq``."""
    if isinstance(x, flint.fmpq):
        return x
    if isinstance(x, bool):
        raise InvalidInput(f"{x!r} is not a number")
    if isinstance(x, int):
        return flint.fmpq(x)
    if isinstance(x, Fraction):
        return flint.fmpq(x.numerator, x.denominator)
    if isinstance(x, float):
        return fmpq_from_float(x)
    sp = _sympy()
    if isinstance(x, sp.Basic) and x.is_Rational:
        return flint.fmpq(int(x.p), int(x.q))
    raise InvalidInput(f"{x!r} is not an exact rational")


def to_sympy(x: object):
    """Convert an exact number to a sympy expression (fmpq -> Rational)."""
    sp = _sympy()
    if isinstance(x, flint.fmpq):
        return sp.Rational(int(x.p), int(x.q))
    if isinstance(x, (int, Fraction)):
        return sp.Rational(x)
    if isinstance(x, float):
        return sp.Rational(*x.as_integer_ratio())
    return sp.sympify(x)


def to_float(x: object) -> float:
    """Nearest float (correctly rounded for rationals) of an exact number.

    Raises
    ------
    InvalidInput
        If the value is outside the range of binary64 floats.
    """
    try:
        if isinstance(x, flint.fmpq):
            return int(x.p) / int(x.q)
        if isinstance(x, (int, float, Fraction)):
            return float(x)
        v = float(_sympy().N(x, 20))
    except OverflowError:
        raise InvalidInput(f"{x} is too large for a float") from None
    if not math.isfinite(v):
        raise InvalidInput(f"{x} does not evaluate to a finite float")
    return v
