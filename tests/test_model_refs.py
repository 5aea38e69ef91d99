"""Citations of docs/model.md by bare section number ("§8") point at the section they mean.

The code, the docs and the README cite the model by number. Two checks keep those numbers
honest: every "§N" cited names a numbered section heading of docs/model.md, and the headings
still carry the numbers the citations were written against (``SECTIONS``, the number -> title
table below, is compared with the headings read from docs/model.md at test time). Inserting or
renumbering a section fails the second check, naming the section that moved, so the citations
are revised with it; appending a section after the last one does not move any.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "docs" / "model.md"

#: The numbered sections of docs/model.md the citations were written against.
SECTIONS = {
    1: "Particle sizes",
    2: "Green compact: sequential deposition",
    3: "The RVE",
    4: "Agglomeration",
    5: "Isotropic sintering",
    6: "Local Particle Rearrangement",
    7: "Rendering to voxels",
    8: "Image stereology",
    9: "Tessellation of sections",
    10: "Sphere geometry",
    11: "What the reference study reported",
    12: "Beyond the reference",
    13: "Pores that close: topology of the compact",
}

HEADING = re.compile(r"^## (\d+)\. (.+?)\s*$", re.M)
CITATION = re.compile(r"§\s?(\d+)")
# where citations live: the package, the documentation sources, the README (build output and
# generated pages left out)
SOURCES = ("voxsinter", "docs", "examples", "benchmarks")
SUFFIXES = {".py", ".pyi", ".md", ".rst", ".toml", ".txt"}
SKIP = {"_build", "generated", "auto_examples", "results", "__pycache__"}


def headings() -> dict[int, str]:
    """Number -> title of every ``## N. Title`` heading of docs/model.md."""
    return {int(n): title for n, title in HEADING.findall(MODEL.read_text(encoding="utf-8"))}


def _files():
    yield ROOT / "README.md"
    for top in SOURCES:
        for path in sorted((ROOT / top).rglob("*")):
            if path.suffix in SUFFIXES and not SKIP & set(path.relative_to(ROOT).parts):
                yield path


def citations() -> list[tuple[str, int, int]]:
    """(file, line, N) of every "§N" outside docs/model.md's own headings."""
    out = []
    for path in _files():
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            out += [(str(path.relative_to(ROOT)), k, int(n)) for n in CITATION.findall(line)]
    return out


def test_headings_are_numbered_in_order():
    numbers = list(headings())
    assert numbers == list(range(1, len(numbers) + 1)), numbers


def test_headings_keep_the_numbers_the_citations_use():
    found = headings()
    moved = {n: (title, found.get(n)) for n, title in SECTIONS.items() if found.get(n) != title}
    assert moved == {}, (
        "docs/model.md's sections moved (number: (was, now)); revise the '§N' citations "
        f"(tests/test_model_refs.py lists them) and SECTIONS: {moved}"
    )


def test_every_citation_names_a_section():
    found = headings()
    cites = citations()
    assert len(cites) > 50  # the code cites the model throughout
    bad = [f"{f}:{k}: §{n}" for f, k, n in cites if n not in found]
    assert bad == [], f"citations of sections docs/model.md does not have: {bad}"


def test_the_patterns():
    """The patterns themselves: a citation and a heading as they are written."""
    assert CITATION.findall("docs/model.md §8 and § 10, not 8") == ["8", "10"]
    assert HEADING.findall("## 12. Beyond the reference\n### 12.1 not this\n") == [
        ("12", "Beyond the reference")
    ]


def test_docs_have_no_control_characters_and_balanced_delimiters():
    # a backslash sequence written through a non-raw string turns \times, \boldsymbol, \frac
    # and \rvert into a tab, a backspace, a form feed and a line break; the first three leave
    # control characters, the last an unmatched \lvert
    for path in [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md", ROOT / "CHANGELOG.md"]:
        text = path.read_text(encoding="utf-8")
        bad = sorted({hex(ord(ch)) for ch in text if ord(ch) < 32 and ch != "\n"})
        assert not bad, f"{path.name}: control characters {bad}"
        pairs = (("\\lvert", "\\rvert"), ("\\lVert", "\\rVert"), ("\\left[", "\\right]"))
        for left, right in pairs:
            assert text.count(left) == text.count(right), f"{path.name}: {left} vs {right}"
