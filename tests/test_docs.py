"""The README and the documentation site: the README stays a short product page whose links resolve,
and the mkdocs site builds strictly (broken links, missing pages, docstrings mkdocstrings cannot read
fail the build)."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
MAX_README_LINES = 200

# Markdown links and images: [text](target) / ![alt](target), and HTML src="..." / href="...".
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HTML = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']""")
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
_CODE = re.compile(r"`[^`\n]*`")
_HASH = re.compile(r"(?<![0-9A-Za-z])[0-9a-f]{7,40}(?![0-9A-Za-z])")


def _prose(text: str) -> str:
    """``text`` without fenced code blocks and inline code spans (links there are not links)."""
    return _CODE.sub("", _FENCE.sub("", text))


def _relative_targets(path: Path) -> list[str]:
    text = _prose(path.read_text(encoding="utf-8"))
    targets = _LINK.findall(text) + _HTML.findall(text)
    return [t for t in targets if not re.match(r"^[a-z][a-z0-9+.-]*:|^#|^//", t, re.I)]


def _markdown_files() -> list[Path]:
    return [README, *sorted(p for p in DOCS.glob("*.md"))]


def test_the_readme_is_a_short_product_page():
    text = README.read_text(encoding="utf-8")
    n = len(text.splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines, at most {MAX_README_LINES}: move detail to docs/"
    hashes = _HASH.findall(text)
    assert not [h for h in hashes if re.search(r"\d", h) and re.search(r"[a-f]", h)], hashes
    for banned in ("issue #", "session"):
        assert banned not in text.lower(), f"README.md says {banned!r}"


def test_the_readme_keeps_its_two_set_up_commands():
    text = README.read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    venv = "python3 -m venv .venv && .venv/bin/pip install -c constraints.txt"
    assert f'{venv} -e ".[test]" && .venv/bin/python -m pytest -q' in text  # CI runs this one
    assert f"{venv} -e . && .venv/bin/rds-gym bench --quick" in text
    assert 'pip install -q -c constraints.txt -e ".[test]" && "$venv"/bin/python -m pytest -q' in ci


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_and_image_exists(path: Path):
    missing = []
    for target in _relative_targets(path):
        file = target.split("#", 1)[0].split("?", 1)[0]
        if file and not (path.parent / file).exists():
            missing.append(target)
    assert not missing, f"{path.relative_to(ROOT)} links to files that do not exist: {missing}"


def test_the_docs_link_to_the_results_folder():
    link = DOCS / "results"
    assert link.is_symlink() and link.resolve() == (ROOT / "results").resolve()


@pytest.mark.docs
@pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None,
    reason='mkdocs is not installed: pip install -c constraints.txt -e ".[docs]"',
)
def test_the_site_builds_strictly(tmp_path: Path):
    site = str(tmp_path / "site")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"), "-d", site],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-5000:]
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "api" / "index.html").is_file()
