"""Concatenate the per-topic benchmark sections into BENCHMARKS.md.

Each ``benchmarks/bench_<topic>.py`` writes ``benchmarks/results/<topic>.md`` (a Markdown
section whose ratios compare nnverify against a baseline measured in the same run). This script
only assembles them; it measures nothing itself.
"""

from __future__ import annotations

import platform
from pathlib import Path

ORDER = ["delta", "a1", "phi", "cli", "simulation", "bounds", "bounds_formation", "montecarlo"]


def main() -> None:
    root = Path(__file__).resolve().parent
    results = root / "results"
    sections = sorted(results.glob("*.md"), key=lambda p: (ORDER.index(p.stem) if p.stem in ORDER else 99, p.stem))
    lines = [
        "# Benchmarks",
        "",
        "Every number below was measured by the script named in its section, on the project's",
        f"2-core machine ({platform.machine()}, Python {platform.python_version()}), with the baseline",
        "measured in the same run. Ratios are nnverify time / baseline time unless a section says",
        "otherwise (smaller is better). Re-run with `python benchmarks/bench_<topic>.py` and",
        "`python benchmarks/collect.py`.",
        "",
    ]
    for p in sections:
        lines.append(p.read_text().rstrip())
        lines.append("")
    (root.parent / "BENCHMARKS.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
