"""``nnverify schema actions|system``: print the JSON Schema of a file format (SPEC section 4).

The schemas ship inside the package (:mod:`nnverify.schemas`); the loaders validate every file
against them before the exact-number parsing. Exit 0; 2 on an unknown name.
"""

from __future__ import annotations

import argparse
import sys

from nnverify.cli.common import EXIT_OK
from nnverify.schemas import SCHEMAS, schema_text


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(SCHEMAS), help="which file format")
    parser.add_argument("--json", action="store_true", help="accepted for uniformity: the output is JSON anyway")


def run(args: argparse.Namespace) -> int:
    sys.stdout.write(schema_text(args.name))
    return EXIT_OK
