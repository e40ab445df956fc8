"""Exact numbers: parsing of input literals and exact conversions (the bottom floor).
"""

from nnverify.numbers.exact import (
    ExactNumber,
    JsonDecimal,
    fmpq_from_float,
    is_rational,
    parse_coordinate,
    to_float,
    to_fmpq,
    to_sympy,
)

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
