"""The README and the documentation site: the README stays a short product page whose links resolve,
and the mkdocs site builds strictly (broken links, missing pages, docstrings mkdocstrings cannot read
fail the build)."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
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
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines, at most {MAX_README_LINES}: move detail to docs/"


# What a user page never says: a commit hash, a work session, an issue number.
_ISSUE = re.compile(r"\bissues? #?\d+|#\d+\b", re.I)


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_user_page_names_a_commit_a_session_or_an_issue(path: Path):
    text = path.read_text(encoding="utf-8")
    hashes = [h for h in _HASH.findall(text) if re.search(r"\d", h) and re.search(r"[a-f]", h)]
    assert not hashes, f"{path.name} names commits: {hashes}"
    assert "session" not in text.lower(), f"{path.name} speaks of a session"
    assert not _ISSUE.findall(text), f"{path.name} names issues: {_ISSUE.findall(text)}"


def _bash_blocks(text: str) -> list[str]:
    return re.findall(r"^```bash\n(.*?)^```", text, re.S | re.M)


def test_the_readme_keeps_its_two_set_up_commands():
    # The test command is the line .ci/run runs "from the README", byte for byte, with CI's own venv
    # (`"$venv"`) where the README has `.venv`.
    commands = [
        line for block in _bash_blocks(README.read_text(encoding="utf-8")) for line in block.splitlines()
    ]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    marker = next(i for i, line in enumerate(ci) if line.startswith("# README, set-up command 2"))
    ci_test = ci[marker + 1].replace('"$venv"', ".venv")
    assert ci_test in commands, (ci_test, commands)
    assert ci_test.endswith("-m pytest -q") and "constraints.txt" in ci_test
    install = "python3 -m venv .venv && .venv/bin/pip install -c constraints.txt -e ."
    install += " && .venv/bin/rds-gym bench --quick"
    assert install in commands


def _section(text: str, heading: str) -> str:
    start = text.index(f"\n{heading}\n")
    end = text.find("\n## ", start + len(heading) + 2)
    return text[start : len(text) if end < 0 else end]


def _glance_tables() -> str:
    """The "at a glance" tables of the committed summaries and their normalised-score sections (the
    tables and the generated "what these tables show" lines), what the README's results quote."""
    tables = []
    for summary in (ROOT / "results" / "bench" / "summary.md", ROOT / "results" / "skill" / "summary.md"):
        if summary.is_file():
            text = summary.read_text(encoding="utf-8")
            for heading in re.findall(r"^## .*(?:at a glance|normalised scores.*)$", text, re.M):
                tables.append(_section(text, heading))
    teach = ROOT / "results" / "teach" / "summary.md"  # the teaching sessions' tables, one per env
    if teach.is_file():
        text = teach.read_text(encoding="utf-8")
        tables += [
            _section(text, h) for h in re.findall(r"^## (?:rds_gym/|Least teacher time).*$", text, re.M)
        ]
    return "\n".join(
        line for table in tables for line in table.splitlines() if line.startswith(("|", "- ", "  - "))
    )


# A number of the README's results prose: a decimal, an exponent or a value above 20 (smaller
# integers are the protocol's counts: 3 training demonstrations, 20 mm, 5 steps, ...).
_NUMBER = re.compile(r"(?<![\w.+-])\d+(?:\.\d+)?(?:e[+-]\d+)?(?![\w.])")


@pytest.mark.parametrize("heading", ["## Results at a glance", "## Verdict", "## Teach it"])
def test_every_number_the_readmes_results_state_is_a_cell_of_a_committed_table(heading: str):
    prose = _prose(_section(README.read_text(encoding="utf-8"), heading))
    prose = "\n".join(line for line in prose.splitlines() if not line.startswith("|"))  # rows: test_bench
    prose = re.sub(r"\]\([^)]*\)", "]", prose)  # link targets are paths, not numbers
    prose = prose.replace("95 % interval", "interval")  # the intervals' level, not a result
    cells = {c.rstrip(".;:") for c in re.findall(r"[^|\s\[\],]+", _glance_tables())}
    assert cells, "no committed summary has an 'at a glance' table"
    numbers = [m[0] for m in _NUMBER.finditer(prose) if not (m[0].isdigit() and int(m[0]) <= 20)]
    missing = [n for n in numbers if n not in cells]
    assert not missing, (
        f"README.md {heading} states numbers no committed 'at a glance' table holds: {missing}"
    )


def test_the_pages_say_the_skill_track_is_in_progress_exactly_while_it_is():
    # Until results/skill/summary.md is committed, the README, the home page and the benchmark page
    # say the skill track's tables are in progress; once it is, the README links it and no page says so.
    summary = ROOT / "results" / "skill" / "summary.md"
    git = subprocess.run(["git", "ls-files", "--error-unmatch", str(summary)], cwd=ROOT, capture_output=True)
    in_git = git.returncode == 0 if b"not a git repository" not in git.stderr else True
    committed = summary.is_file() and in_git
    readme = README.read_text(encoding="utf-8")
    pages = {
        "README.md": _section(readme, "## Results at a glance"),
        "docs/index.md": (DOCS / "index.md").read_text(encoding="utf-8"),
        "docs/benchmark.md": (DOCS / "benchmark.md").read_text(encoding="utf-8"),
    }
    for page, text in pages.items():
        says = "in progress" in " ".join(text.split())
        assert says != committed, (
            f"results/skill/summary.md committed: {committed}; {page} says in progress: {says}"
        )
    if committed:
        assert "(results/skill/summary.md)" in readme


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
    site, config = str(tmp_path / "site"), str(ROOT / "mkdocs.yml")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", config, "-d", site],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-5000:]
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "api" / "index.html").is_file()


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), re.S | re.M)


def _shown_code() -> list[tuple[Path, int]]:
    """The blocks a user runs as they are: the README's quick start (its score snippet names the
    reader's own agent), and every block of getting started and of the agents page."""
    quick_start = _python_blocks(README).index(
        re.findall(
            r"^```python\n(.*?)^```",
            _section(README.read_text(encoding="utf-8"), "## Quick start"),
            re.S | re.M,
        )[0]
    )
    pages = (DOCS / "getting-started.md", DOCS / "agents.md")
    return [(README, quick_start)] + [(p, i) for p in pages for i in range(len(_python_blocks(p)))]


_SHOWN_CODE = _shown_code()


@pytest.mark.parametrize(
    ("path", "index"), _SHOWN_CODE, ids=lambda x: x.name if isinstance(x, Path) else str(x)
)
def test_the_python_the_readme_and_docs_show_runs_as_it_is(path: Path, index: int, tmp_path: Path):
    # Each ```python block of the README, getting started and the agents page, run on its own as a
    # user would paste it (in an empty folder: the files it saves stay there).
    code = _python_blocks(path)[index]
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, f"{path.name} block {index}:\n{code}\n{done.stderr[-3000:]}"


def test_the_readme_and_docs_show_python():
    assert [p.name for p, _ in _SHOWN_CODE].count("getting-started.md") >= 2
    assert any(p == README for p, _ in _SHOWN_CODE)


def _hook():
    spec = importlib.util.spec_from_file_location("include_section", DOCS / "hooks" / "include_section.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_included_section_is_the_reports_text_up_to_its_next_heading(tmp_path: Path):
    hook = _hook()
    (tmp_path / "r.md").write_text("# R\n\n## a\n\nA text\n\n### a.1\n\nsub\n\n## b\n\nB text\n")
    page = 'x\n<!-- include-section: r.md "## a" -->\ny'
    assert hook.expand(page, tmp_path) == "x\nA text\n\n### a.1\n\nsub\ny"
    assert hook.expand('<!-- include-section: r.md "## b" -->', tmp_path) == "B text"
    with pytest.raises(hook.SectionError, match="no heading '## c'"):
        hook.expand('<!-- include-section: r.md "## c" -->', tmp_path)
    with pytest.raises(hook.SectionError, match="not a file of the repository"):
        hook.expand('<!-- include-section: ../outside.md "## a" -->', tmp_path)


# The "score your own agent" page shows two examples as files and what they printed: each is run as it
# is, and the page's numbers must be what it prints (the bootstrap intervals aside).
EXAMPLES = {"score_controller.py": 12, "score_sb3_ppo.py": 10}
_ROW = re.compile(r"^\| (seen|held-out|offset) \|")
SPLITS = {"seen", "held-out", "offset"}


def _rows(text: str) -> dict[str, list[str]]:
    rows = {}
    for line in text.splitlines():
        if _ROW.match(line):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows[cells[0]] = cells
    return rows


def _estimate(cell: str) -> float:
    return float(cell.split(" [")[0])


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_the_page_shows_each_example_and_its_output(name: str):
    page = (DOCS / "score-your-agent.md").read_text(encoding="utf-8")
    example = DOCS / "examples" / name
    assert f'--8<-- "docs/examples/{name}"' in page
    assert f'--8<-- "docs/examples/{example.stem}.out"' in page
    assert len(example.read_text(encoding="utf-8").splitlines()) <= EXAMPLES[name]
    assert set(_rows((DOCS / "examples" / f"{example.stem}.out").read_text())) == SPLITS


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_each_examples_agent_passes_the_skill_track_and_runs_an_episode(name: str, monkeypatch):
    # Fast: the file runs as it is up to its score_agent call, which is taken over here: the call's
    # arguments are the page's, the agent passes the skill track's information check, and it runs one
    # clean episode from the first seen start under the skill protocol (the full call: the slow test).
    from dataclasses import replace

    import rds_gym.bench
    from rds_gym.bench.evaluate import CONDITIONS, evaluate_agent
    from rds_gym.bench.protocol import SKILL_PROTOCOL, check_information
    from rds_gym.protocol import TRAIN_DEMOS

    calls = []

    def take(agent, shape, **kwargs):
        calls.append((agent, shape, kwargs))
        return type("Report", (), {"markdown": lambda self: "(taken over by the test)"})()

    monkeypatch.setattr(rds_gym.bench, "score_agent", take)
    code = (DOCS / "examples" / name).read_text(encoding="utf-8")
    exec(compile(code, str(DOCS / "examples" / name), "exec"), {"__name__": "__main__"})
    ((agent, shape, kwargs),) = calls
    assert shape == "Sshape" and kwargs["quick"] is True, (shape, kwargs)
    assert check_information(agent, "skill", TRAIN_DEMOS)[-1] != "scored reference"
    protocol = replace(SKILL_PROTOCOL, draws=0)  # no offset starts: one episode
    (rec,) = evaluate_agent(
        agent, "rds_gym/LasaDraw-v0", shape, CONDITIONS[:1], demos=(0,), protocol=protocol
    )
    assert rec["split"] == "seen" and np.isfinite(rec["sea"]), rec
    if name == "score_controller.py":  # the page shows it succeeding from every seen start
        assert rec["success"], rec


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_each_example_prints_what_the_page_shows(name: str):
    example = DOCS / "examples" / name
    done = subprocess.run(
        [sys.executable, str(example)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    got, shown = _rows(done.stdout), _rows((DOCS / "examples" / f"{example.stem}.out").read_text())
    assert set(got) == set(shown) == SPLITS, done.stdout
    for split, row in got.items():
        _, shapes, episodes, iqm, median, sea, success, stall, observes = row
        assert [shapes, episodes, success, stall, observes] == [shown[split][i] for i in (1, 2, 6, 7, 8)]
        assert abs(_estimate(iqm) - _estimate(shown[split][3])) <= 0.02, (split, iqm, shown[split][3])
        assert abs(_estimate(median) - _estimate(shown[split][4])) <= 0.02, (split, median, shown[split][4])
        assert float(sea) == pytest.approx(float(shown[split][5]), rel=0.02)
        assert "scored reference" not in observes  # the skill track: never the scored demonstration
    # 3 seen starts, 4 held-out, 2 draws x 4 offsets x 3 seen starts (quick=True) on one shape
    assert [got[s][2] for s in ("seen", "held-out", "offset")] == ["3", "4", "24"]
    if name == "score_controller.py":
        assert got["seen"][8] == "state+goal+time+training reference"
    else:
        assert got["seen"][8] == "state+goal+time"  # plain PPO: no reference in its observation


def _table(text: str, first_header_cell: str) -> tuple[list[str], list[list[str]]]:
    """The Markdown table of ``text`` whose header starts with ``first_header_cell``: header, rows."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_header_cell} |"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return [c.strip() for c in lines[start].strip().strip("|").split("|")], rows


def test_the_paper_pages_table_i_is_accuracy_md_s():
    # docs/paper.md shows Table I with fewer columns and the paper's numbers beside each row: every
    # cell must be the one results/paper/accuracy.md (written by `rds-gym reproduce accuracy`) has.
    page_head, page_rows = _table((DOCS / "paper.md").read_text(encoding="utf-8"), "Row")
    report_head, report_rows = _table((ROOT / "results/paper/accuracy.md").read_text(encoding="utf-8"), "Row")

    def name(cell: str) -> str:  # footnote marks and notes differ between the two
        return re.sub(r"\s*[¹²]\s*(\(1 GMR\))?", "", cell).strip()

    report = {name(r[0]): dict(zip(report_head, r, strict=True)) for r in report_rows}
    column = {
        "SEA [mm²] full rollout": "SEA [mm²] full rollout",
        "SEA [mm²] to 1st arrival": "SEA [mm²] to 1st arrival (1 mm)",
        "V_rmse [mm/s]": "V_rmse [mm/s] training points",
        "GP length [mm]": "GP length [mm] (min–max)",
        "bound binds (low / high, of 26)": "length bound binds (low / high)",
        "arrived": "arrived within 1 mm",
    }
    paper = {"paper SEA": "SEA [mm²] full rollout", "paper V_rmse": "V_rmse [mm/s] training points"}
    assert set(page_head[1:]) == set(column) | set(paper), page_head
    assert [name(r[0]) for r in page_rows] == [n for n in report if not n.endswith("(paper)")]
    for row in page_rows:
        cells = dict(zip(page_head, row, strict=True))
        ours = report[name(row[0])]
        for shown, source in column.items():
            assert cells[shown] in (ours[source].removesuffix(" of 26"), ours[source] or "–"), (row[0], shown)
        theirs = report.get(f"{name(row[0])} (paper)")
        for shown, source in paper.items():
            assert cells[shown] == (theirs[source] if theirs else "–"), (row[0], shown)


def test_the_paper_pages_stall_table_is_stall_md_s():
    # docs/paper.md's stall rates per offset are results/paper/stall.md's first table (written by
    # `rds-gym reproduce stall`), an interval of a rate that is 0 everywhere shown as 0.
    page_head, page_rows = _table((DOCS / "paper.md").read_text(encoding="utf-8"), "stall rate [%]")
    report_head, report_rows = _table((ROOT / "results/paper/stall.md").read_text(encoding="utf-8"), "agent")
    assert page_head[1:] == report_head[1:], (page_head, report_head)
    report = {r[0]: r[1:] for r in report_rows}
    assert len(page_rows) == len(report)
    for row in page_rows:
        agent = re.sub(r"\s*\(.*\)$", "", row[0].strip("*"))
        assert [c if c != "0" else "0 [0, 0]" for c in row[1:]] == report[agent], agent
