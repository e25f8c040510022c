"""Aligned text columns for the printed tables of an analysis (``musclerun analyze``)."""

from __future__ import annotations

from collections.abc import Collection, Sequence

GAP = "  "  # between two columns


def columns(
    header: Sequence[str], rows: Sequence[Sequence[str]], *, left: Collection[int] = (0,)
) -> list[str]:
    """The lines of a table: the header, then one line per row.

    Each column is as wide as its widest cell, the header's included, with ``GAP`` between
    two columns; the columns whose index is in ``left`` (names, words) are aligned left,
    the others (numbers) right, so that the digits of a column line up under its header.
    Trailing blanks are dropped. ValueError when a row has another number of cells.
    """
    n = len(header)
    for row in rows:
        if len(row) != n:
            raise ValueError(f"a row of {len(row)} cells in a table of {n} columns: {row!r}")
    widths = [max(len(cells[i]) for cells in (header, *rows)) for i in range(n)]

    def line(cells: Sequence[str]) -> str:
        parts = [
            cell.ljust(width) if i in left else cell.rjust(width)
            for i, (cell, width) in enumerate(zip(cells, widths, strict=True))
        ]
        return GAP.join(parts).rstrip()

    return [line(header), *(line(row) for row in rows)]
