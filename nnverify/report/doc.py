"""A tiny document model shared by the Markdown and the PDF writer of :mod:`nnverify.report`.

A report is built once as a list of blocks; :mod:`.markdown` and :mod:`.pdf` render the same
blocks, so the two files always carry the same content. Text is plain Unicode (the PDF writer
embeds a Unicode TrueType font). Inline markup: ``**bold**`` and backtick code spans (commands,
``--flags``, file names), which both writers render verbatim in a monospace font.

Mathematics is written in clean Unicode throughout (‖z‖, ≤, λ₂, δ_i, Ψ): :func:`typeset` turns the
ASCII forms the computations use in their messages (``||z||``, ``<=``, ``lambda_2``, ``Psi``) into
it, outside code spans, so every section reads the same.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from nnverify.errors import InvalidInput

__all__ = [
    "Bullets",
    "Code",
    "Document",
    "Figure",
    "Heading",
    "Paragraph",
    "Table",
    "inline_spans",
    "plain_text",
    "typeset",
]

# ASCII math -> Unicode (applied outside code spans); order matters (longer patterns first)
_MATH = [
    (re.compile(r"\|\|"), "‖"),
    (re.compile(r"<="), "≤"),
    (re.compile(r">="), "≥"),
    (re.compile(r"!="), "≠"),
    (re.compile(r"(?<=\s)->(?=\s)"), "→"),
    (re.compile(r"(?<=\s)--(?=\s)"), "—"),
    (re.compile(r"\^2(?![\d.])"), "²"),
    (re.compile(r"\blambda_2\b|\blambda_2(?=\()"), "λ₂"),
    (re.compile(r"\blambda_min\b"), "λ_min"),
    (re.compile(r"\blambda_max\b"), "λ_max"),
    (re.compile(r"\bsqrt\("), "√("),
    (re.compile(r"\bPsi\b"), "Ψ"),
    (re.compile(r"\bPhi\b"), "Φ"),
    (re.compile(r"\bdelta(?=_i\b|\b)"), "δ"),
    (re.compile(r"\bsum_i\b"), "Σ_i"),
    (re.compile(r"\bsum_k\b"), "Σ_k"),
    (re.compile(r"\bphi_i\b"), "φ_i"),
    (re.compile(r"\beta_i\b"), "η_i"),
    (re.compile(r"\bB_delta\b"), "B_δ"),
]

_SPAN = re.compile(r"(`[^`]+`|\*\*[^*]+\*\*)")


def typeset(text: str) -> str:
    """ASCII math in ``text`` as Unicode (‖·‖, ≤, ≥, λ₂, √, Ψ, δ), code spans left verbatim."""
    out = []
    for part in re.split(r"(`[^`]+`)", text):
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(part)
            continue
        for pat, rep in _MATH:
            part = pat.sub(rep, part)
        out.append(part)
    return "".join(out)


def inline_spans(text: str) -> list[tuple[str, str]]:
    """Split ``text`` into ("plain" | "bold" | "code", content) runs (markers removed); the plain and
    bold runs are typeset (:func:`typeset`), code runs are verbatim."""
    runs = []
    for part in _SPAN.split(text):
        if not part:
            continue
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            runs.append(("code", part[1:-1]))
        elif part.startswith("**") and part.endswith("**") and len(part) > 4:
            runs.append(("bold", typeset(part[2:-2])))
        else:
            runs.append(("plain", typeset(part)))
    return runs


def plain_text(text: str) -> str:
    """``text`` without inline markers, typeset (for table cells, headings and captions)."""
    return "".join(t for _, t in inline_spans(text))


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 1


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Code:
    text: str


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str | None = None

    def __post_init__(self) -> None:
        for k, row in enumerate(self.rows):
            if len(row) != len(self.header):
                raise InvalidInput(
                    f"report table {self.caption!r}: row {k} has {len(row)} cells, header has {len(self.header)}"
                )


@dataclass(frozen=True)
class Figure:
    path: Path
    caption: str
    width_fraction: float = 0.9


Block = Heading | Paragraph | Bullets | Code | Table | Figure


@dataclass
class Document:
    """An ordered list of blocks with a title."""

    title: str
    blocks: list[Block] = field(default_factory=list)

    def heading(self, text: str, level: int = 1) -> None:
        self.blocks.append(Heading(text, level))

    def para(self, text: str) -> None:
        self.blocks.append(Paragraph(text))

    def bullets(self, items: list[str]) -> None:
        self.blocks.append(Bullets(tuple(items)))

    def code(self, text: str) -> None:
        self.blocks.append(Code(text))

    def table(self, header: list[str], rows: list[list[str]], caption: str | None = None) -> None:
        self.blocks.append(Table(tuple(header), tuple(tuple(str(c) for c in r) for r in rows), caption))

    def figure(self, path: Path, caption: str, width_fraction: float = 0.9) -> None:
        self.blocks.append(Figure(Path(path), caption, width_fraction))
