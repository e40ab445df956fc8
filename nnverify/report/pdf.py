"""Render a :class:`~nnverify.report.doc.Document` as one self-contained PDF (fpdf2).

Figures are embedded (PNG), tables typeset with fpdf2's table layout, and text set in the DejaVu
fonts that ship with matplotlib, so Greek letters and mathematical symbols (delta, ||z||, <=)
print as in the Markdown file.
"""

from __future__ import annotations

from pathlib import Path

from nnverify.errors import InvalidInput
from nnverify.report.doc import Bullets, Code, Document, Figure, Heading, Paragraph, Table

__all__ = ["render_pdf"]


def _font_dir() -> Path:
    import matplotlib

    return Path(matplotlib.get_data_path()) / "fonts" / "ttf"


def _setup_fonts(pdf) -> None:  # noqa: ANN001 - fpdf.FPDF
    d = _font_dir()
    pdf.add_font("DejaVu", "", str(d / "DejaVuSans.ttf"))
    pdf.add_font("DejaVu", "B", str(d / "DejaVuSans-Bold.ttf"))
    pdf.add_font("DejaVu", "I", str(d / "DejaVuSans-Oblique.ttf"))
    pdf.add_font("DejaVuMono", "", str(d / "DejaVuSansMono.ttf"))


def _column_widths(tab: Table) -> tuple[float, ...]:
    lengths = []
    for c in range(len(tab.header)):
        cells = [tab.header[c]] + [r[c] for r in tab.rows]
        lengths.append(min(max(len(s) for s in cells), 40) + 2)
    return tuple(float(x) for x in lengths)


def render_pdf(doc: Document, path: Path) -> int:
    """Write ``doc`` to ``path`` as PDF; return the number of pages.

    Raises
    ------
    InvalidInput
        A figure file named in the document does not exist.
    """
    from fpdf import FPDF
    from fpdf.enums import TableCellFillMode
    from fpdf.fonts import FontFace

    pdf = FPDF(orientation="P", unit="mm", format="A4")
    pdf.set_auto_page_break(auto=True, margin=15)
    pdf.set_margins(18, 15, 18)
    pdf.set_title(doc.title)
    pdf.set_creator("nnverify")
    _setup_fonts(pdf)
    pdf.add_page()
    pdf.set_font("DejaVu", "B", 16)
    pdf.multi_cell(0, 8, doc.title, new_x="LMARGIN", new_y="NEXT")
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
            pdf.multi_cell(0, 6.5, b.text, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1)
        elif isinstance(b, Paragraph):
            pdf.set_font("DejaVu", "", 9.5)
            pdf.multi_cell(0, 5, b.text, markdown=True, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1.5)
        elif isinstance(b, Bullets):
            pdf.set_font("DejaVu", "", 9.5)
            for item in b.items:
                pdf.set_x(pdf.l_margin + 3)
                pdf.multi_cell(width - 3, 5, "\u2022 " + item, markdown=True, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1.5)
        elif isinstance(b, Code):
            pdf.set_font("DejaVuMono", "", 8.5)
            pdf.set_fill_color(240, 240, 240)
            pdf.multi_cell(0, 4.5, b.text.rstrip("\n"), fill=True, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1.5)
        elif isinstance(b, Table):
            if b.caption:
                pdf.set_font("DejaVu", "I", 9)
                pdf.multi_cell(0, 5, b.caption, new_x="LMARGIN", new_y="NEXT")
            pdf.set_font("DejaVu", "", 7.5 if len(b.header) > 6 else 8.5)
            with pdf.table(
                col_widths=_column_widths(b),
                line_height=4.6,
                text_align="LEFT",
                cell_fill_color=(245, 245, 250),
                cell_fill_mode=TableCellFillMode.ROWS,
                headings_style=FontFace(emphasis="BOLD", fill_color=(220, 225, 240)),
                repeat_headings=1,
            ) as table:
                for row in (b.header,) + b.rows:
                    r = table.row()
                    for cell in row:
                        r.cell(cell)
            pdf.ln(2.5)
        elif isinstance(b, Figure):
            fig_no += 1
            if not Path(b.path).is_file():
                raise InvalidInput(f"report: figure file {b.path} does not exist")
            from PIL import Image

            with Image.open(b.path) as im:
                px_w, px_h = im.size
            w = width * b.width_fraction
            h = w * px_h / px_w
            max_h = pdf.eph - 20
            if h > max_h:
                w, h = w * max_h / h, max_h
            if pdf.will_page_break(h + 12):
                pdf.add_page()
            pdf.image(str(b.path), x=pdf.l_margin + (width - w) / 2, w=w, h=h)
            pdf.set_font("DejaVu", "I", 8.5)
            pdf.multi_cell(0, 4.5, f"Figure {fig_no}. {b.caption}", new_x="LMARGIN", new_y="NEXT")
            pdf.ln(2)
    pdf.output(str(path))
    return int(pdf.page_no())
