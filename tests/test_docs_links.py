"""Every relative link and image in README.md and docs/**/*.md points at a file that
exists, every ``#anchor`` at a heading of its target (GitHub's slugs), and the README
stays a short guide (at most 250 lines)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README_MAX_LINES = 250

_FENCE = re.compile(r"^\s*(```|~~~)")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
_HTML_COMMENT = re.compile(r"<!--.*?-->", re.S)


def _prose(text: str, blank_code: bool = True) -> list[str]:
    """The lines of ``text`` outside fenced code blocks and HTML comments (inline code
    blanked unless ``blank_code`` is false)."""
    text = _HTML_COMMENT.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    out, fenced = [], False
    for line in text.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
            out.append("")
            continue
        out.append("" if fenced else re.sub(r"`[^`]*`", "``", line) if blank_code else line)
    return out


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text: markup dropped, lower case, punctuation other
    than ``-`` and ``_`` removed, each space a hyphen."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text
    text = re.sub(r"<[^>]+>", "", text).replace("`", "")
    text = text.strip().lower()
    text = "".join(c for c in text if c.isalnum() or c in " -_")
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of the markdown file ``path`` (repeats numbered -1, -2, ... as GitHub does)."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(path.read_text(), blank_code=False):
        m = _HEADING.match(line)
        if not m:
            continue
        s = slug(m.group(2))
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def broken_links(path: Path) -> list[str]:
    """The relative links and images of ``path`` that do not resolve, one line each."""
    bad = []
    for no, line in enumerate(_prose(path.read_text()), 1):
        for m in _LINK.finditer(line):
            target = m.group(1)
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:, ...
                continue
            file, _, anchor = target.partition("#")
            dest = (path.parent / file).resolve() if file else path.resolve()
            where = f"{path}:{no}: {target}"
            if not dest.exists():
                bad.append(f"{where}: no such file")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                bad.append(f"{where}: no heading #{anchor} in {dest.name}")
    return bad


def documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


@pytest.mark.parametrize("path", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_image_resolves(path):
    assert broken_links(path) == []


def test_the_readme_is_a_short_guide():
    n = len((ROOT / "README.md").read_text().splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines, at most {README_MAX_LINES}"


def test_the_checker_catches_a_broken_link_image_and_anchor(tmp_path):
    (tmp_path / "sub").mkdir()
    twice = "## Delay, architectures and passivity\n\n"
    (tmp_path / "sub" / "there.md").write_text("# Title\n\n" + twice + twice)
    (tmp_path / "pic.png").write_bytes(b"png")
    doc = tmp_path / "doc.md"
    doc.write_text(
        "# Doc\n\n## A `code` heading: *here*\n\n"
        "[ok](sub/there.md) [ok](sub/there.md#delay-architectures-and-passivity) "
        "[ok](sub/there.md#delay-architectures-and-passivity-1) ![ok](pic.png) [ok](#a-code-heading-here) "
        "[web](https://example.org/missing.md) [dir](sub)\n\n"
        "[gone](sub/missing.md) and ![gone](missing.png)\n\n"
        "[bad anchor](sub/there.md#no-such-heading) [bad local](#nowhere)\n\n"
        "```\n[in code](not/checked.md)\n# not a heading\n```\n"
        "`[inline](not/checked.md)` <!-- [comment](not/checked.md) -->\n")
    bad = broken_links(doc)
    assert len(bad) == 4, bad
    assert "sub/missing.md: no such file" in bad[0] and "missing.png: no such file" in bad[1]
    assert "no heading #no-such-heading in there.md" in bad[2] and "#nowhere: no heading #nowhere" in bad[3]
    assert slug("Transparency: the impedance the operator feels") == \
        "transparency-the-impedance-the-operator-feels"
    assert slug("Start-up: a newcomer's first `yanksim` and a second one") == \
        "start-up-a-newcomers-first-yanksim-and-a-second-one"
