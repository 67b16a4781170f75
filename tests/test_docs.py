"""The README and docs/*.md: every relative link and image points to a file that exists (and an anchor to a heading
of it), and the README stays a short page for users."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
README_MAX_CHARS = 14_500  # Table 8 holds both episode blocks side by side, and the paper's three learners twice
# Pages that another branch of issue 12 writes (the reproduction's own page, beside uavsearch/reproduce.py). A link to
# one is allowed while it is absent on this branch, and checked like any other once it exists: drop the entry then.
PENDING = {ROOT / "docs" / "reproduce.md"}

# [text](target) and ![alt](target), the target up to whitespace or ')'; an optional "title" after it is dropped.
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.DOTALL | re.MULTILINE)
_INLINE_CODE = re.compile(r"`[^`\n]*`")


def _prose(text: str) -> str:
    """The page without fenced code blocks, indented code lines and inline code, where brackets are not links."""
    kept, in_code, prev_blank = [], False, True
    for ln in _FENCE.sub("", text).splitlines():
        # an indented code block starts after a blank line; an indented line right after text continues a list item
        in_code = ln.startswith("    ") and (in_code or prev_blank) or (in_code and not ln.strip())
        if not in_code:
            kept.append(ln)
        prev_blank = not ln.strip()
    return _INLINE_CODE.sub("", "\n".join(kept))


def links(text: str) -> list[str]:
    return _LINK.findall(_prose(text))


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped (hyphens and underscores kept), spaces to hyphens."""
    s = re.sub(r"[`*]", "", heading.strip().lower())
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(text: str) -> set[str]:
    out: set[str] = set()
    for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*\s*$", _FENCE.sub("", text), re.MULTILINE):
        base = slug(m.group(1))
        name, k = base, 1
        while name in out:  # GitHub numbers repeated headings: x, x-1, x-2
            name, k = f"{base}-{k}", k + 1
        out.add(name)
    return out


def _shown(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else path.name


def broken_links(page: Path, pending: set[Path] = frozenset()) -> list[str]:
    """The relative links of ``page`` whose file, or heading anchor, does not exist (a missing file in ``pending``
    passes)."""
    text = page.read_text()
    bad = []
    for target in links(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):  # http:, https:, mailto: ...
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            if dest not in pending:
                bad.append(f"{target} (no file {_shown(dest)})")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest.read_text()):
            bad.append(f"{target} (no heading #{anchor} in {_shown(dest)})")
    return bad


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_relative_links_and_images_exist(page):
    assert broken_links(page, PENDING) == []


def test_readme_is_short():
    n = len((ROOT / "README.md").read_text())
    assert n <= README_MAX_CHARS, f"README.md has {n} characters, at most {README_MAX_CHARS}: move detail to docs/"


def test_readme_shows_a_committed_picture():
    images = re.findall(r"!\[[^\]]*\]\(([^)\s]+)", _prose((ROOT / "README.md").read_text()))
    assert images and all(t.endswith(".png") and (ROOT / t).is_file() for t in images)


def test_the_checker_finds_broken_links(tmp_path):
    (tmp_path / "there.md").write_text("# A heading, with `code`\n")
    page = tmp_path / "page.md"
    page.write_text("[ok](there.md) [ok](there.md#a-heading-with-code) [x](missing.md) ![x](img/none.png)\n"
                    "[x](there.md#nowhere) [web](https://example.org/x.md) `[code](skipped.md)`\n\n"
                    "    [indented code](skipped.md)\n\n- a list item\n    [its continuation](gone.md)\n")
    bad = broken_links(page)
    assert [b.split()[0] for b in bad] == ["missing.md", "img/none.png", "there.md#nowhere", "gone.md"]
    pending = broken_links(page, {tmp_path / "missing.md"})
    assert [b.split()[0] for b in pending] == ["img/none.png", "there.md#nowhere", "gone.md"]
