"""mkdocs hook: include one section of a Markdown report the code wrote, as it is on disk.

A page line ``<!-- include-section: results/bench/summary.md "## rds_gym/LasaDraw-v0: at a glance" -->``
is replaced by that report's text below the named heading, up to the next heading of the same or a
higher level (the heading itself is left out: the page gives its own). The path is relative to the
repository root. A missing file or heading fails the build, so a page never shows a table that is
not in the committed report (nothing is retyped).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
DIRECTIVE = re.compile(r'^<!-- include-section: (?P<path>\S+) "(?P<heading>#+ [^"]+)" -->$', re.M)


class SectionError(ValueError):
    """An ``include-section`` line names a file or heading that does not exist."""


def section(text: str, heading: str, source: str = "the report") -> str:
    """The lines of ``text`` below the line ``heading`` up to the next heading of its level or higher."""
    lines = text.splitlines()
    if heading not in lines:
        raise SectionError(f"{source} has no heading {heading!r}")
    level = len(heading) - len(heading.lstrip("#"))
    start = lines.index(heading) + 1
    end = len(lines)
    for i in range(start, len(lines)):
        hashes = len(lines[i]) - len(lines[i].lstrip("#"))
        if 0 < hashes <= level and lines[i][hashes : hashes + 1] == " ":
            end = i
            break
    return "\n".join(lines[start:end]).strip("\n")


def expand(markdown: str, root: Path = ROOT) -> str:
    """``markdown`` with every ``include-section`` line replaced by the section it names."""

    def one(m: re.Match[str]) -> str:
        path = (root / m["path"]).resolve()
        if not path.is_relative_to(root.resolve()) or not path.is_file():
            raise SectionError(f"include-section: {m['path']} is not a file of the repository")
        return section(path.read_text(encoding="utf-8"), m["heading"], m["path"])

    return DIRECTIVE.sub(one, markdown)


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    """mkdocs' page hook."""
    return expand(markdown)
