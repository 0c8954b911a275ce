"""The README and the docs site: length, links, the nav of mkdocs.yml, and the speed page's
numbers against the committed benchmark output docs/bench.json. No simulation, no MkDocs."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
MKDOCS = ROOT / "mkdocs.yml"
BENCH = DOCS / "bench.json"
SPEED = DOCS / "speed.md"

README_MAX_LINES = 200

_FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.S | re.M)
_CODE_SPAN = re.compile(r"`[^`\n]*`")
_INLINE_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REF_LINK = re.compile(r"^\s*\[[^\]]+\]:\s*(\S+)", re.M)
_MARKER = re.compile(r"<!--\s*bench\.json:\s*([\w.]+)\s*-->")


def relative_links(markdown: str) -> list[str]:
    """The link and image targets of ``markdown`` that are relative paths (no scheme, no
    bare anchor), outside code, without their ``#anchor``."""
    text = _CODE_SPAN.sub("", _FENCE.sub("", markdown))
    targets = _INLINE_LINK.findall(text) + _REF_LINK.findall(text)
    result = []
    for target in targets:
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("#"):
            continue
        result.append(target.split("#", 1)[0])
    return result


def nav_pages(config: str) -> list[str]:
    """The Markdown pages listed under ``nav:`` in the text of mkdocs.yml."""
    match = re.search(r"^nav:\s*\n((?:[ \t]+.*\n?|\s*\n)*)", config, re.M)
    assert match, "mkdocs.yml has no nav"
    return re.findall(r"([\w./-]+\.md)\s*$", match.group(1), re.M)


# --- README -----------------------------------------------------------------------------------

def test_readme_is_short():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"


def test_readme_links_resolve():
    links = relative_links(README.read_text(encoding="utf-8"))
    assert links, "README.md links to nothing: the parser is broken"
    missing = [link for link in links if not (ROOT / link).is_file()]
    assert not missing, f"README.md links to missing files: {missing}"


def test_readme_links_every_page():
    linked = {Path(link).resolve() for link in relative_links(README.read_text(encoding="utf-8"))}
    pages = set(DOCS.glob("*.md"))
    assert {p.resolve() for p in pages} <= linked, "a docs page is not linked from README.md"


def test_index_lists_the_pages_the_readme_does():
    """The overview's table of pages and the README's list name the same pages (the README
    also links the overview itself and the API reference, which the overview is and links)."""
    def pages(text: str) -> set[str]:
        return {Path(link).name for link in relative_links(text) if link.endswith(".md")}

    readme = README.read_text(encoding="utf-8")
    listed = readme[readme.index("## Documentation"):]
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    table = index[index.index("## Pages"):index.index("## Quick start")]
    assert pages(listed) - {"index.md"} == pages(table)


def test_link_parser_finds_and_skips():
    text = ("[a](docs/a.md) ![p](docs/p.png \"t\") [web](https://x.org/y.md) [s](#top) "
            "`[c](code.md)`\n```\n[f](fenced.md)\n```\n[r]: docs/r.md#x\n")
    assert relative_links(text) == ["docs/a.md", "docs/p.png", "docs/r.md"]


# --- the site ---------------------------------------------------------------------------------

def test_mkdocs_config():
    config = MKDOCS.read_text(encoding="utf-8")
    assert re.search(r"^docs_dir:\s*docs\s*$", config, re.M)
    assert re.search(r"^theme:\s*\n\s+name:\s*material\s*$", config, re.M)


def test_nav_pages_exist_and_cover_docs():
    pages = nav_pages(MKDOCS.read_text(encoding="utf-8"))
    assert "index.md" in pages
    missing = [page for page in pages if not (DOCS / page).is_file()]
    assert not missing, f"mkdocs.yml lists missing pages: {missing}"
    assert len(pages) == len(set(pages)), "a page is listed twice in the nav"
    unlisted = sorted(p.name for p in DOCS.glob("*.md") if p.name not in pages)
    assert not unlisted, f"pages in docs/ but not in the nav: {unlisted}"


@pytest.mark.parametrize("page", sorted(p.name for p in DOCS.glob("*.md")))
def test_page_links_stay_in_docs(page):
    """Every relative link of a page resolves to a file inside docs/ (strict MkDocs rejects
    links that leave docs_dir; files elsewhere are named in code spans instead)."""
    source = DOCS / page
    for link in relative_links(source.read_text(encoding="utf-8")):
        target = (source.parent / link).resolve()
        assert target.is_relative_to(DOCS.resolve()), f"{page}: {link} leaves docs/"
        assert target.is_file(), f"{page}: {link} does not exist"


# --- the speed page against docs/bench.json ---------------------------------------------------

def _cells(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


def _code(cell: str) -> str | None:
    match = re.fullmatch(r"`([^`]+)`", cell)
    return match.group(1) if match else None


def _lookup(node: dict, row: str, column: str):
    """``node[row][column]``; else ``node[column][row]`` (the scaling tables hold columns
    first); a scalar ``node[row]`` under the column ``value``."""
    if row in node:
        entry = node[row]
        if isinstance(entry, dict):
            return entry[column]
        if column == "value":
            return entry
        raise KeyError(f"{row}: a scalar, but the column is {column!r}, not 'value'")
    return node[column][row]


def agrees(cell: str, value) -> bool:
    """Does the table cell show ``value``, rounded to the digits shown? Strings must be equal.
    ``167,506`` is 167506 +- 0.5, ``0.62`` is +- 0.005, ``1.4e-4`` is +- 0.05e-4."""
    if isinstance(value, str):
        return cell == value
    text = cell.replace(",", "")
    if not re.fullmatch(r"-?\d+(\.\d+)?(e-?\d+)?", text):
        return False
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.partition(".")[2])
    tolerance = 0.5 * 10.0 ** (int(exponent or 0) - decimals)
    return math.isfinite(value) and abs(float(text) - value) <= tolerance * (1 + 1e-9)


def bench_cells(markdown: str, bench: dict) -> tuple[list[tuple], list[str]]:
    """Every table cell of ``markdown`` marked as quoting bench.json, and the problems found.

    A table follows a line ``<!-- bench.json: PATH -->`` (PATH a dotted key of the file). Its
    cells are checked where the row's first cell and the column's header are both code spans:
    the row key and the column key in the node at PATH. Every row must have such a key."""
    lines = markdown.splitlines()
    checked, problems = [], []
    for index, line in enumerate(lines):
        marker = _MARKER.search(line)
        if not marker:
            continue
        path = marker.group(1)
        node = bench
        for part in path.split("."):
            node = node[part]
        table = []
        for row in lines[index + 1:]:
            if not row.strip().startswith("|"):
                break
            table.append(_cells(row))
        if len(table) < 3:
            problems.append(f"{path}: no table after the marker")
            continue
        header, rows = table[0], table[2:]
        columns = [(i, _code(name)) for i, name in enumerate(header) if _code(name)]
        if not columns:
            problems.append(f"{path}: no column names a key of bench.json")
        for cells in rows:
            row = _code(cells[0])
            if row is None:
                problems.append(f"{path}: row {cells[0]!r} names no key of bench.json")
                continue
            for i, column in columns:
                try:
                    value = _lookup(node, row, column)
                except (KeyError, TypeError) as exc:
                    problems.append(f"{path}: {row} / {column}: not in bench.json ({exc})")
                    continue
                checked.append((path, row, column, cells[i], value))
                if not agrees(cells[i], value):
                    problems.append(f"{path}: {row} / {column}: the page says {cells[i]}, "
                                    f"bench.json has {value!r}")
    return checked, problems


def test_speed_page_quotes_bench_json():
    bench = json.loads(BENCH.read_text(encoding="utf-8"))
    checked, problems = bench_cells(SPEED.read_text(encoding="utf-8"), bench)
    assert not problems, "\n".join(problems)
    tables = {path for path, *_ in checked}
    assert {"machine", "measurements", "ratios", "scaling.steps_per_s_by_n",
            "scaling.worm_steps_per_s_by_batch"} <= tables
    assert len(checked) >= 60, f"only {len(checked)} numbers checked"
    # every measurement and ratio of the file is on the page
    quoted = {(path, row) for path, row, *_ in checked}
    for path in ("measurements", "ratios"):
        absent = [key for key in bench[path] if (path, key) not in quoted]
        assert not absent, f"bench.json {path} not on the speed page: {absent}"


def test_bench_check_catches_a_wrong_number():
    bench = json.loads(BENCH.read_text(encoding="utf-8"))
    page = SPEED.read_text(encoding="utf-8")
    raw = bench["measurements"]["raw mj_step (exact model)"]["rate"]
    cell, wrong = f"| {raw:,.0f} |", f"| {raw + 100:,.0f} |"
    assert cell in page
    _, problems = bench_cells(page.replace(cell, wrong, 1), bench)
    assert len(problems) == 1 and f"{raw + 100:,.0f}" in problems[0]
    _, problems = bench_cells(page.replace("`closed loop, ODE`", "`closed loop, odE`", 1), bench)
    assert problems
    assert agrees("1.4e-4", 1.416e-4) and not agrees("1.5e-4", 1.416e-4)
    assert agrees("0.62", 0.6217) and not agrees("0.63", 0.6217)
    assert agrees("9,958,583", 9958582.8) and not agrees("9,958,580", 9958582.8)
