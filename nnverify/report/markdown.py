"""Render a :class:`~nnverify.report.doc.Document` as GitHub-flavoured Markdown."""

from __future__ import annotations

import os
from pathlib import Path

from nnverify.report.doc import Bullets, Code, Document, Figure, Heading, Paragraph, Table, typeset

__all__ = ["render_markdown"]


def _cell(text: str) -> str:
    return typeset(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(doc: Document, *, base: Path) -> str:
    """Markdown text of ``doc``; figure paths are written relative to ``base`` (the .md's folder)."""
    out: list[str] = [f"# {typeset(doc.title)}", ""]
    fig_no = 0
    for b in doc.blocks:
        if isinstance(b, Heading):
            out += ["#" * (b.level + 1) + " " + typeset(b.text), ""]
        elif isinstance(b, Paragraph):
            out += [typeset(b.text), ""]
        elif isinstance(b, Bullets):
            out += [f"- {typeset(item)}" for item in b.items] + [""]
        elif isinstance(b, Code):
            out += ["```", b.text.rstrip("\n"), "```", ""]
        elif isinstance(b, Table):
            if b.caption:
                out += [f"*{typeset(b.caption)}*", ""]
            out.append("| " + " | ".join(_cell(h) for h in b.header) + " |")
            out.append("|" + "|".join("---" for _ in b.header) + "|")
            out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in b.rows]
            out.append("")
        elif isinstance(b, Figure):
            fig_no += 1
            rel = Path(os.path.relpath(b.path, base)).as_posix()
            # "Report figure k": the paper's own Figures 1-4 keep their numbers
            out += [f"![Report figure {fig_no}]({rel})", "", f"*Report figure {fig_no}. {typeset(b.caption)}*", ""]
    return "\n".join(out).rstrip() + "\n"
