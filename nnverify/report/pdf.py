"""Render a :class:`~nnverify.report.doc.Document` as one self-contained PDF (fpdf2).

Figures are embedded (PNG), tables typeset with fpdf2's table layout, and text set in the DejaVu
fonts that ship with matplotlib, so Greek letters and mathematical symbols (δ, ‖z‖, ≤) print as in
the Markdown file.

Text is written run by run (:func:`~nnverify.report.doc.inline_spans`), never through fpdf2's
own markdown (which reads ``--`` as underline and ate the dashes of ``--json``): bold runs in
the bold face, code spans (commands, ``--flags``) verbatim in DejaVu Sans Mono and kept on one
line. Table columns are sized so that no word is broken: each column is at least as wide as its
longest word, the rest of the page width goes to the columns with the most text, and a table
whose words cannot fit is set in a smaller font.
"""

from __future__ import annotations

from pathlib import Path

from nnverify.errors import InvalidInput
from nnverify.report.doc import (
    Bullets,
    Code,
    Document,
    Figure,
    Heading,
    Paragraph,
    Table,
    inline_spans,
    plain_text,
)

__all__ = ["column_layout", "render_pdf"]

_FONT_SIZES = (8.5, 8.0, 7.5, 7.0, 6.5, 6.0, 5.5)
_CELL_PAD = 1.0  # mm of padding on each side of a cell's text
_SLACK = 1.5  # mm per column for fpdf2's own cell margins and rounding


def _font_dir() -> Path:
    import matplotlib

    return Path(matplotlib.get_data_path()) / "fonts" / "ttf"


def _setup_fonts(pdf) -> None:
    d = _font_dir()
    pdf.add_font("DejaVu", "", str(d / "DejaVuSans.ttf"))
    pdf.add_font("DejaVu", "B", str(d / "DejaVuSans-Bold.ttf"))
    pdf.add_font("DejaVu", "I", str(d / "DejaVuSans-Oblique.ttf"))
    pdf.add_font("DejaVuMono", "", str(d / "DejaVuSansMono.ttf"))


def column_layout(pdf, header: tuple[str, ...], rows: tuple[tuple[str, ...], ...], width: float
                  ) -> tuple[float, list[float], bool]:
    """(font size, column widths in mm, words_fit) for a table of plain-text cells.

    The largest size of :data:`_FONT_SIZES` at which every column can be as wide as its longest
    word (header in bold) within ``width``; the remaining width is shared in proportion to how
    much each column's longest cell exceeds its longest word (a column never gets wider than its
    longest cell needs). ``words_fit`` is False only if even the smallest size cannot avoid
    breaking a word.
    """
    cols = list(zip(header, *rows))
    extra = 2 * _CELL_PAD + _SLACK
    for size in _FONT_SIZES:
        mins, nats = [], []
        for col in cols:
            pdf.set_font("DejaVu", "B", size)
            head_words = [pdf.get_string_width(w) for w in col[0].split()] or [0.0]
            head_full = pdf.get_string_width(col[0])
            pdf.set_font("DejaVu", "", size)
            words = [pdf.get_string_width(w) for c in col[1:] for w in c.split()] or [0.0]
            full = [pdf.get_string_width(c) for c in col[1:]] or [0.0]
            mins.append(max(max(head_words), max(words)) + extra)
            nats.append(max(head_full, max(full)) + extra)
        if sum(mins) <= width or size == _FONT_SIZES[-1]:
            fits = sum(mins) <= width
            if not fits:
                return size, [width * m / sum(mins) for m in mins], False
            widths = list(mins)
            spare = width - sum(widths)
            want = [max(n - m, 0.0) for n, m in zip(nats, mins)]
            for _ in range(len(cols)):  # water-filling: columns that reach their natural width drop out
                # (1e-9 mm below: layout slack, not a tolerance)
                open_ = [k for k in range(len(cols)) if want[k] > 1e-9]
                if spare <= 1e-9 or not open_:  # layout slack, not a tolerance
                    break
                total = sum(want[k] for k in open_)
                given = 0.0
                for k in open_:
                    g = min(want[k], spare * want[k] / total)
                    widths[k] += g
                    want[k] -= g
                    given += g
                spare -= given
            return size, widths, True
    raise AssertionError("unreachable")


def _write_runs(pdf, text: str, *, size: float, h: float) -> None:
    """Write a paragraph's runs with word wrapping; code spans in the mono font, on one line."""
    right = pdf.w - pdf.r_margin
    for kind, run in inline_spans(text):
        if kind == "code":
            pdf.set_font("DejaVuMono", "", size * 0.95)
            w = pdf.get_string_width(run)
            if pdf.get_x() + w > right and w <= right - pdf.l_margin and pdf.get_x() > pdf.l_margin + 1:
                pdf.ln(h)
            pdf.write(h, run)
        else:
            pdf.set_font("DejaVu", "B" if kind == "bold" else "", size)
            pdf.write(h, run)
    pdf.ln(h)


def _table(pdf, b: Table, width: float) -> None:
    from fpdf.enums import TableCellFillMode
    from fpdf.fonts import FontFace

    header = tuple(plain_text(c) for c in b.header)
    rows = tuple(tuple(plain_text(c) for c in r) for r in b.rows)
    if b.caption:
        # keep the caption with its table: start a page when the caption, the header and a first
        # row would not fit (layout heights in mm, not tolerances)
        if pdf.get_y() + 5 + 3 * 7 > pdf.h - pdf.b_margin:
            pdf.add_page()
        pdf.set_font("DejaVu", "I", 9)
        pdf.multi_cell(0, 5, plain_text(b.caption), align="L", new_x="LMARGIN", new_y="NEXT")
    size, widths, _ = column_layout(pdf, header, rows, width)
    pdf.set_font("DejaVu", "", size)
    with pdf.table(
        col_widths=tuple(widths),
        width=min(sum(widths), pdf.epw),  # float round-off must not exceed the page
        align="LEFT",
        line_height=size * 0.55,
        padding=_CELL_PAD,
        text_align="LEFT",
        cell_fill_color=(245, 245, 250),
        cell_fill_mode=TableCellFillMode.ROWS,
        headings_style=FontFace(emphasis="BOLD", fill_color=(220, 225, 240)),
        repeat_headings=1,
    ) as table:
        for row in (header,) + rows:
            r = table.row()
            for cell in row:
                r.cell(cell)
    pdf.ln(2.5)


def _figure(pdf, b: Figure, width: float, fig_no: int) -> None:
    from PIL import Image

    if not Path(b.path).is_file():
        raise InvalidInput(f"report: figure file {b.path} does not exist")
    with Image.open(b.path) as im:
        px_w, px_h = im.size
    w = width * b.width_fraction
    h = w * px_h / px_w
    max_h = pdf.eph - 20
    if h > max_h:
        w, h = w * max_h / h, max_h
    room = pdf.h - pdf.b_margin - pdf.get_y() - 14  # space left on this page for image + caption
    if h > room:
        if room >= 0.6 * h:  # shrink a little rather than leave a page with only a figure
            w, h = w * room / h, room
        else:
            pdf.add_page()
    pdf.image(str(b.path), x=pdf.l_margin + (width - w) / 2, w=w, h=h)
    pdf.set_font("DejaVu", "I", 8.5)
    # "Report figure k": the paper's own Figures 1-4 keep their numbers
    pdf.multi_cell(0, 4.5, f"Report figure {fig_no}. {plain_text(b.caption)}", align="L", new_x="LMARGIN",
                   new_y="NEXT")
    pdf.ln(2)


def render_pdf(doc: Document, path: Path) -> int:
    """Write ``doc`` to ``path`` as PDF; return the number of pages.

    Raises
    ------
    InvalidInput
        A figure file named in the document does not exist.
    """
    from fpdf import FPDF

    pdf = FPDF(orientation="P", unit="mm", format="A4")
    pdf.set_auto_page_break(auto=True, margin=15)
    pdf.set_margins(18, 15, 18)
    pdf.set_title(plain_text(doc.title))
    pdf.set_creator("nnverify")
    _setup_fonts(pdf)
    pdf.add_page()
    pdf.set_font("DejaVu", "B", 16)
    pdf.multi_cell(0, 8, plain_text(doc.title), align="L", new_x="LMARGIN", new_y="NEXT")
    pdf.ln(3)
    width = pdf.epw
    fig_no = 0
    for b in doc.blocks:
        if isinstance(b, Heading):
            size = {1: 13, 2: 11.5}.get(b.level, 10.5)
            if pdf.will_page_break(30):
                pdf.add_page()
            pdf.ln(2)
            pdf.set_font("DejaVu", "B", size)
            pdf.multi_cell(0, 6.5, plain_text(b.text), align="L", new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1)
        elif isinstance(b, Paragraph):
            _write_runs(pdf, b.text, size=9.5, h=5)
            pdf.ln(1.5)
        elif isinstance(b, Bullets):
            left = pdf.l_margin
            for item in b.items:
                pdf.set_x(left)
                pdf.set_font("DejaVu", "", 9.5)
                pdf.write(5, "\u2022 ")
                pdf.set_left_margin(left + 4)
                _write_runs(pdf, item, size=9.5, h=5)
                pdf.set_left_margin(left)
            pdf.ln(1.5)
        elif isinstance(b, Code):
            pdf.set_font("DejaVuMono", "", 8.5)
            pdf.set_fill_color(240, 240, 240)
            pdf.multi_cell(0, 4.5, b.text.rstrip("\n"), fill=True, align="L", new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1.5)
        elif isinstance(b, Table):
            _table(pdf, b, width)
        elif isinstance(b, Figure):
            fig_no += 1
            _figure(pdf, b, width, fig_no)
    pdf.output(str(path))
    return int(pdf.page_no())
