"""The one writer of generated blocks in the project's markdown.

A generated block is the text between ``<!-- NAME:start -->`` and ``<!-- NAME:end -->``
in a markdown file. Every script that writes figures into a document (``yanksim
reproduce``'s Results block in README.md, ``python -m app.reports.bench``'s bench block,
tools/measure_live.py's live block, tools/measure_feel.py's feel block,
tools/measure_live_transparency.py's transparency-live block) goes through
:func:`replace_block`, so the markers mean one thing everywhere and a missing marker is
the same clear error.
"""

from __future__ import annotations

from pathlib import Path


def markers(name: str) -> tuple[str, str]:
    """The start and end markers of block ``name``."""
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


def _span(text: str, name: str, where: str) -> tuple[int, int]:
    """Where the block's text lies in ``text``: from just after the start marker to just
    before the end marker. ValueError naming ``where`` and the missing marker."""
    start, end = markers(name)
    missing = [m for m in (start, end) if m not in text]
    if missing:
        raise ValueError(f"{where}: the markers of block {name!r} are missing: {' and '.join(missing)} "
                         "not found")
    i = text.index(start) + len(start)
    j = text.find(end, i)
    if j < 0:
        raise ValueError(f"{where}: the markers of block {name!r} are out of order: {end} comes before "
                         f"{start}")
    return i, j


def block_of(text: str, name: str, where: str = "text") -> str:
    """The text of block ``name`` in ``text``, without its markers and surrounding blank lines."""
    i, j = _span(text, name, where)
    return text[i:j].strip("\n")


def read_block(path, name: str) -> str:
    """The text of block ``name`` in the file ``path``."""
    return block_of(Path(path).read_text(), name, str(path))


def replace_block(path, name: str, text: str) -> None:
    """Replace block ``name`` in the file ``path`` by ``text`` (markers kept, a blank line
    on each side so the markdown renders the same whatever ``text`` ends with); everything
    outside the markers is left byte for byte. ValueError naming the file and the missing
    marker if either is absent; the file is then not written."""
    path = Path(path)
    doc = path.read_text()
    i, j = _span(doc, name, str(path))
    path.write_text(f"{doc[:i]}\n\n{text.strip(chr(10))}\n\n{doc[j:]}")
