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

import flint

from nnverify.errors import InvalidInput
from nnverify.numbers.arbeval import Imprecise, apply_node
from nnverify.numbers.convert import from_sympy, rational_value
from nnverify.numbers.field import FieldElem
from nnverify.numbers.parse_fast import parse_fast
from nnverify.numbers.trans import TransReal

__all__ = [
    "ExactNumber",
    "JsonDecimal",
    "fmpq_from_float",
    "is_rational",
    "parse_coordinate",
    "to_exact",
    "to_float",
    "to_fmpq",
    "to_sympy",
]

ExactNumber = flint.fmpq | FieldElem | TransReal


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
    _check_magnitude(parsed, where=where, text=json_repr(value) if isinstance(value, JsonDecimal) or not isinstance(value, str) else repr(value[:80]))
    return parsed


def _check_magnitude(value: ExactNumber, *, where: str, text: str) -> None:
    if len(text) > 80:
        text = text[:60] + "..."
    if isinstance(value, flint.fmpq):
        mag = abs(value)
        if value != 0 and not (_MIN_MAGNITUDE <= mag <= _MAX_MAGNITUDE):
            raise InvalidInput(
                f"{where}: {text} is outside the supported magnitude range "
                "2^-256 .. 2^256 (rescale the problem)"
            )
        return
    if isinstance(value, FieldElem):  # exact comparisons
        mag = abs(value)
        if not (_MIN_MAGNITUDE <= mag <= _MAX_MAGNITUDE):
            raise InvalidInput(f"{where}: {text} is outside the supported magnitude range 2^-256 .. 2^256")
        return
    ball = None
    for prec in (64, 256, 1024):
        try:
            ball = abs(value.arb(prec))
            break
        except Imprecise:
            continue
    if ball is not None and (ball > flint.arb(_MAX_MAGNITUDE) or
                             (ball < flint.arb(_MIN_MAGNITUDE) and not ball.contains(0))):
        raise InvalidInput(f"{where}: {text} is outside the supported magnitude range 2^-256 .. 2^256")


def _parse_coordinate(value: object, *, where: str) -> ExactNumber:
    """Parse one coordinate without the magnitude check (see :func:`parse_coordinate`)."""
    if isinstance(value, bool) or value is None:
        raise InvalidInput(f"{where}: {json_repr(value)} is not a number (booleans and null are not coordinates)")
    if isinstance(value, JsonDecimal):
        return _decimal_checked(str(value), where=where)
    if isinstance(value, int):
        if value.bit_length() > 4 * MAX_LITERAL_DIGITS:
            raise InvalidInput(f"{where}: an integer of {value.bit_length()} bits is beyond the limit MAX_LITERAL_DIGITS")
        return flint.fmpq(value)
    if isinstance(value, (FieldElem, TransReal)):
        return value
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


# ---- limits checked before anything is computed (each names itself in its message) ----
MAX_TEXT = 4000          # characters of one string coordinate
MAX_LITERAL_DIGITS = 1000  # digits of one number literal (JSON number or inside a string)
MAX_DECIMAL_EXPONENT = 400  # |e| of a literal 1.5e-7 (magnitudes are bounded by 2^256 anyway)
MAX_NODES = 2000         # operations and numbers of one expression
MAX_DEPTH = 60           # nesting depth of one expression (parentheses, unary signs, calls)
MAX_BITS = 1 << 16       # estimated size of an exact intermediate (bits of numerators/denominators)
MAX_ROOT = 64            # largest root degree q of x^(p/q)
MAX_EXP_ARG = 1024       # |x| for exp, sinh, cosh and for x*log(b) of b^x
MAX_TRIG_ARG = 2**4096   # |x| for sin, cos, tan


def _shorten(text: str) -> str:
    return text if len(text) <= 60 else text[:40] + f"... ({len(text)} characters)"


def _reject(where: str, text: str, why: str) -> InvalidInput:
    return InvalidInput(f"{where}: {_shorten(text)!r} {why}")


_LITERAL_PARTS = re.compile(r"^[+-]?(\d*)\.?(\d*)(?:[eE]([+-]?\d+))?$")


def _literal_ok(lit: str) -> str | None:
    """None if the decimal literal is within the limits, else the violated limit."""
    m = _LITERAL_PARTS.match(lit.strip())
    if not m:
        return None
    ip, fp, ex = m.group(1), m.group(2), m.group(3)
    if len(ip) + len(fp) > MAX_LITERAL_DIGITS:
        return f"has more than {MAX_LITERAL_DIGITS} digits (limit MAX_LITERAL_DIGITS)"
    if ex is not None and (len(ex.lstrip("+-")) > 6 or abs(int(ex)) > MAX_DECIMAL_EXPONENT):
        return f"has a decimal exponent beyond +-{MAX_DECIMAL_EXPONENT} (limit MAX_DECIMAL_EXPONENT)"
    return None


def _decimal_checked(text: str, *, where: str) -> flint.fmpq:
    bad = _literal_ok(text)
    if bad:
        raise _reject(where, text, bad)
    return _decimal_to_fmpq(text)


_FORBIDDEN_CHARS = re.compile(r"[^0-9A-Za-z_\s.,+\-*/^()]")


def _prescan(s: str, text: str, where: str) -> None:
    if len(s) > MAX_TEXT:
        raise _reject(where, text, f"is longer than {MAX_TEXT} characters (limit MAX_TEXT)")
    # only the documented syntax reaches sympy's parser: Python operators outside it (//, %, @,
    # comparisons, ...) are evaluated eagerly by sympy even with evaluate=False, before any limit
    # is checked (e.g. 9^9^9//9^9^9 would compute 9^(9^9))
    bad = _FORBIDDEN_CHARS.search(s)
    if bad is not None or "//" in s:
        what = "//" if bad is None else bad.group(0)
        raise _reject(where, text, f"uses {what!r}, which is not part of the number syntax "
                      "(numbers, + - * / ^, parentheses, sqrt, pi, E, exp, log, trigonometric functions)")
    depth = run = 0
    for ch in s:
        if ch == "(":
            depth += 1
            if depth > MAX_DEPTH:
                raise _reject(where, text, f"nests deeper than {MAX_DEPTH} (limit MAX_DEPTH)")
        elif ch == ")":
            depth -= 1
        if ch in "+-":
            run += 1
            if run > MAX_DEPTH:
                raise _reject(where, text, f"has more than {MAX_DEPTH} consecutive signs (limit MAX_DEPTH)")
        elif not ch.isspace():
            run = 0
    for lit in _NUMBER_LITERAL.findall(s):
        bad = _literal_ok(lit)
        if bad:
            raise _reject(where, text, f"contains a number literal that {bad}")


def _parse_string(text: str, *, where: str) -> ExactNumber:
    s = text.strip()
    if not s:
        raise InvalidInput(f"{where}: the empty string is not a number")
    if len(s) > MAX_TEXT:
        raise _reject(where, text, f"is longer than {MAX_TEXT} characters (limit MAX_TEXT)")
    lowered = s.lower()
    if lowered in {"nan", "inf", "+inf", "-inf", "infinity", "-infinity", "oo", "-oo", "zoo"}:
        raise _reject(where, text, "is not a finite real number")
    if not _SAFE_CHARS.match(s):
        raise InvalidInput(f"{where}: cannot parse {_shorten(text)!r} as a number (unexpected characters)")
    _prescan(s, text, where)
    for name in _IDENT.findall(_NUMBER_LITERAL.sub(" ", s)):
        if name not in _ALLOWED_NAMES:
            raise _reject(where, text, f"is not a real constant (unknown name {name[:30]!r}; allowed are numbers, "
                          "+-*/^, sqrt, pi, E, exp, log, trigonometric functions)")
    if _LITERAL_PARTS.match(s):
        try:  # a plain decimal string is exact, like a JSON number
            return _decimal_to_fmpq(s)
        except (ValueError, ZeroDivisionError):
            pass
    fast = parse_fast(s)  # the algebraic subset (sqrt, trig of rational multiples of pi): no sympy
    if fast is not None:
        return fast
    from sympy.parsing.sympy_parser import (
        parse_expr,
        rationalize,
        standard_transformations,
    )

    try:
        expr = parse_expr(s.replace("^", "**"), local_dict=_locals(), evaluate=False,
                          transformations=standard_transformations + (rationalize,))
    except Exception:  # noqa: BLE001 - any parser failure (incl. tokenize.TokenError) is bad input
        raise InvalidInput(f"{where}: cannot parse {_shorten(text)!r} as a number") from None
    return _normalise_sympy(expr, where=where, text=text)


def _locals() -> dict:
    sp = _sympy()
    names = {n: getattr(sp, n) for n in _ALLOWED_NAMES if hasattr(sp, n)}
    names.update({"e": sp.E, "ln": sp.log, "abs": sp.Abs, "E": sp.E, "pi": sp.pi})
    return names


def _normalise_sympy(expr, *, where: str, text: str) -> ExactNumber:
    """Check the limits on the (unevaluated) tree, then convert it to an exact number."""
    sp = _sympy()
    if not isinstance(expr, sp.Expr):
        raise _reject(where, text, "is not a number")
    if expr.free_symbols:
        raise _reject(where, text, "is not a constant")
    if expr.has(sp.nan, sp.zoo, sp.oo, -sp.oo, sp.I):
        raise _reject(where, text, "is not a finite real number")
    limits_check(expr, where=where, text=text)
    try:
        value = from_sympy(expr)
    except ZeroDivisionError:
        raise _reject(where, text, "is not a finite number (division by zero)") from None
    except (ValueError, ArithmeticError) as exc:
        raise _reject(where, text, f"is not a real number ({str(exc)[:80]})") from None
    if isinstance(value, TransReal):
        value = _transcendental(value, expr, where=where, text=text)
    return value


def _transcendental(value: TransReal, expr, *, where: str, text: str) -> ExactNumber:
    """A transcendental coordinate (a polynomial quotient in atoms): checked to have a real ball."""
    for prec in (64, 256, 1024, 4096, 8192):
        try:
            value.arb(prec)
            return value
        except (Imprecise, ZeroDivisionError, ValueError):
            continue
    sp = _sympy()
    try:  # only to name the reason in the message
        ev = _rebuild(expr)
        not_real = bool(ev.has(sp.I)) or ev.is_real is False
    except (ZeroDivisionError, ValueError, OverflowError, RecursionError, TypeError):
        not_real = False
    if not_real:
        raise _reject(where, text, "is not real")
    raise _reject(where, text, "cannot be evaluated as a real number (no certified enclosure)")


def _rebuild(e):
    if not e.args:
        return e
    return e.func(*[_rebuild(a) for a in e.args])


def limits_check(expr, *, where: str, text: str) -> None:
    """Reject (InvalidInput) an expression whose evaluation would exceed the size limits.

    Walks the unevaluated tree bottom-up with an estimate of the bit size of every exact
    intermediate (sums and products add sizes, x^n multiplies by |n|) and a 64-bit ball of
    every value (for the arguments of exp / sin / powers), before anything large is computed.
    """
    count = [0]
    _walk(expr, 0, count, where, text)


def _walk(e, depth: int, count: list, where: str, text: str):
    sp = _sympy()
    count[0] += 1
    if count[0] > MAX_NODES:
        raise _reject(where, text, f"has more than {MAX_NODES} operations (limit MAX_NODES)")
    if depth > MAX_DEPTH:
        raise _reject(where, text, f"nests deeper than {MAX_DEPTH} (limit MAX_DEPTH)")
    if e.is_Rational:
        bits = int(e.p).bit_length() + int(e.q).bit_length()
        return bits, _ball(e, [])
    if not e.args:
        return 2, _ball(e, [])
    if isinstance(e, sp.Pow):
        hb, vb = _walk(e.args[0], depth + 1, count, where, text)
        _, vx = _walk(e.args[1], depth + 1, count, where, text)
        bits = _pow_bits(e, hb, vb, vx, where, text)
        return bits, _ball(e, [vb, vx])
    res = [_walk(a, depth + 1, count, where, text) for a in e.args]
    bits = sum(h for h, _ in res) + len(res)
    vals = [v for _, v in res]
    f = type(e)
    if f in (sp.exp, sp.sinh, sp.cosh):
        if vals[0] is None or not abs(vals[0]) < MAX_EXP_ARG:
            raise _reject(where, text, f"has {f.__name__} of an argument beyond +-{MAX_EXP_ARG} (limit MAX_EXP_ARG)")
    elif f in (sp.sin, sp.cos, sp.tan) and (vals[0] is None or not abs(vals[0]) < flint.arb(MAX_TRIG_ARG)):
        raise _reject(where, text, f"has {f.__name__} of an argument beyond 2^4096 (limit MAX_TRIG_ARG)")
    if bits > MAX_BITS:
        raise _reject(where, text, f"is too large to evaluate exactly (estimated {bits} bits > {MAX_BITS}, limit MAX_BITS)")
    return bits, _ball(e, vals)


def _pow_bits(e, hb: int, vb, vx, where: str, text: str) -> int:
    x = e.args[1]
    q = rational_value(x)
    if q is not None:
        num, den = int(q.p), int(q.q)
        if den > MAX_ROOT:
            raise _reject(where, text, f"takes a root of degree {den} > {MAX_ROOT} (limit MAX_ROOT)")
        bits = abs(num) * max(hb, 1)
        if bits > MAX_BITS:
            raise _reject(where, text, f"has a power too large to evaluate exactly (about {bits} bits > {MAX_BITS}, limit MAX_BITS)")
        return bits
    # x not rational: b^x = exp(x log b)
    if vb is None or vx is None or not vb > 0:
        raise _reject(where, text, "has a power b^x with x irrational and b not provably positive")
    if not abs(vx * vb.log()) < MAX_EXP_ARG:
        raise _reject(where, text, f"has a power b^x with |x log b| beyond {MAX_EXP_ARG} (limit MAX_EXP_ARG)")
    return hb + 2


def _ball(e, vals):
    if any(v is None for v in vals):
        return None
    old = flint.ctx.prec
    flint.ctx.prec = 64
    try:
        return apply_node(e, vals)
    except (Imprecise, ZeroDivisionError, ValueError, ArithmeticError):
        return None
    finally:
        flint.ctx.prec = old


def is_rational(x: object) -> bool:
    """True when ``x`` is held as an exact rational (``fmpq``, ``int`` or ``Fraction``)."""
    return isinstance(x, (flint.fmpq, int, Fraction)) and not isinstance(x, bool)


def to_exact(x: object) -> ExactNumber:
    """Convert an exact number (fmpq, int, Fraction, float, FieldElem, TransReal, sympy) to the
    package's exact types: fmpq, FieldElem or TransReal."""
    if isinstance(x, (flint.fmpq, FieldElem, TransReal)):
        return x
    if isinstance(x, bool):
        raise InvalidInput(f"{x!r} is not a number")
    if isinstance(x, int):
        return flint.fmpq(x)
    if isinstance(x, Fraction):
        return flint.fmpq(x.numerator, x.denominator)
    if isinstance(x, float):
        return fmpq_from_float(x)
    if isinstance(x, str):
        return parse_coordinate(x, where="number")
    sp = _sympy()
    if isinstance(x, sp.Basic):
        return from_sympy(x)
    raise InvalidInput(f"{x!r} is not an exact number")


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
    if isinstance(x, (FieldElem, TransReal)):
        return x.to_sympy()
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
        if isinstance(x, (int, float, Fraction, FieldElem, TransReal)):
            return float(x)
        v = float(from_sympy(x))
    except OverflowError:
        raise InvalidInput(f"{x} is too large for a float") from None
    if not math.isfinite(v):
        raise InvalidInput(f"{x} does not evaluate to a finite float")
    return v
