"""Exact numbers: parsing of input literals and exact conversions (the bottom floor).

The exact types: :class:`flint.fmpq` (rationals), :class:`FieldElem` (an element of a real
number field Q(theta): exact zero test, sign by ball evaluation) and :class:`TransReal`
(transcendental constants: certified enclosures, Lindemann–Weierstrass zero test, otherwise
:class:`nnverify.errors.Undecided`).
"""

import nnverify.numbers.compositum as _compositum  # noqa: F401 - registers the compositum
from nnverify.numbers.exact import (
    ExactNumber,
    JsonDecimal,
    fmpq_from_float,
    is_rational,
    parse_coordinate,
    to_exact,
    to_float,
    to_fmpq,
    to_sympy,
)
from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal

from nnverify.numbers.psd import is_psd_rational
from nnverify.numbers.sign import ball, exact_sign

__all__ = [
    "ExactNumber",
    "FieldElem",
    "JsonDecimal",
    "TransReal",
    "ball",
    "exact_sign",
    "fmpq_from_float",
    "is_psd_rational",
    "is_rational",
    "parse_coordinate",
    "to_exact",
    "to_float",
    "to_fmpq",
    "to_sympy",
]
