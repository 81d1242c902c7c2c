"""The docs hold together: the README stays a front door (at most 200 lines), every relative
Markdown link in README.md and docs/*.md reaches an existing file (and heading, where it names
one), and the Dockerfile installs through the lock with the CPU torch wheel."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.test_wheel import SOURCES

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^\s*(```|~~~)")
EXTERNAL = ("http://", "https://", "mailto:", "ftp://")


def prose_lines(text: str) -> list[str]:
    """The lines outside fenced code blocks, inline code spans removed."""
    lines, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            lines.append(re.sub(r"`[^`]*`", "", line))
    return lines


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading's anchor in a Markdown file (repeats get -1, -2, ... as on GitHub)."""
    seen: dict[str, int] = {}
    found = set()
    text = path.read_text()
    fenced = False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        match = None if fenced else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if match:
            base = slug(match.group(1))
            n = seen.get(base, 0)
            found.add(base if n == 0 else f"{base}-{n}")
            seen[base] = n + 1
    return found


def links(path: Path) -> list[str]:
    return [m.group(1) for line in prose_lines(path.read_text()) for m in LINK.finditer(line)]


def test_the_readme_is_a_front_door_of_at_most_200_lines():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines; move sections to docs/"
    assert lines[0] == "# swarm-isac"
    quick = lines.index("## Quick start")
    assert lines[quick + 2 : quick + 5] == ["```", "make demo", "make test"]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_reaches_a_file_and_its_heading(doc):
    broken = []
    for target in links(doc):
        if target.startswith(EXTERNAL):
            continue
        path_part, _, anchor = target.partition("#")
        dest = doc if not path_part else (doc.parent / path_part).resolve()
        if not dest.exists():
            broken.append(f"{target}: no file {dest.relative_to(ROOT)}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{doc.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_link_checker_sees_links_and_headings():
    """The check above is not vacuous: the README links into docs/, headings slug as GitHub."""
    assert {"docs/operator.md", "docs/service.md"} <= set(links(ROOT / "README.md"))
    wanted = "several-targets-at-once-k--2-issue-17"
    assert slug("Several targets at once: K = 2 (issue 17)") == wanted
    assert slug("`simulate` output") == "simulate-output"
    assert "what-the-metrics-mean" in anchors(ROOT / "docs" / "operator.md")


def test_the_dockerfile_installs_the_sources_through_the_lock_with_cpu_torch():
    dockerfile = (ROOT / "Dockerfile").read_text()
    copied = {
        src for line in dockerfile.splitlines() if line.startswith("COPY ")
        for src in line.split()[1:-1]
    }  # fmt: skip
    assert copied == {*SOURCES, "requirements-lock.txt"}
    install = " ".join(dockerfile.split())
    assert "pip install --no-cache-dir -c requirements-lock.txt" in install
    assert "--extra-index-url https://download.pytorch.org/whl/cpu ." in install
    lock = (ROOT / "requirements-lock.txt").read_text().splitlines()
    assert "torch==2.13.0+cpu" in lock  # only the CPU index has it: no CUDA torch resolves
