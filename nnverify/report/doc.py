"""A tiny document model shared by the Markdown and the PDF writer of :mod:`nnverify.report`.

A report is built once as a list of blocks; :mod:`.report_md` and :mod:`.report_pdf` render the
same blocks, so the two files always carry the same content. Text is plain Unicode (the PDF
writer embeds a Unicode TrueType font); ``**bold**`` spans are the only inline markup.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from nnverify.errors import InvalidInput

__all__ = ["Code", "Document", "Figure", "Heading", "Paragraph", "Table", "Bullets"]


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
