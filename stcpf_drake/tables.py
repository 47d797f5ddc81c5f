"""Plain-text tables for the command line."""
from __future__ import annotations


def aligned(header: list[str], rows: list[list[str]]) -> str:
    """Columns padded to their widest cell, two spaces apart, one line per row."""
    widths = [max(len(line[c]) for line in [header] + rows) for c in range(len(header))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(line, widths)).rstrip()
                     for line in [header] + rows) + "\n"
