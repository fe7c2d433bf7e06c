"""The documentation keeps to what it promises: every figure it links exists and every figure in docs/ is linked;
README's headline numbers are the docs/results.md table cells they are copied from; no tracker references or
notes about who worked when, in the docs or in the code's comments and docstrings; a README under 200 lines whose
glossary sits in its first 80. Plain text parsing only (no torch, no project import), so it runs in a second."""
from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
RESULTS = DOCS / "results.md"
CODE_DIRS = ("workbench", "analysis", "recorders", "scenes", "tests", "benchmarks", "urdf")


def doc_files() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


# ---------------------------------------------------------------------------------------------------------------
# (a) figures

IMAGE = re.compile(r"!\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)|<img\b[^>]*\bsrc=[\"']([^\"']+)[\"']")


def linked_images(md: Path) -> list[Path]:
    text = md.read_text(encoding="utf-8")
    out = []
    for m in IMAGE.finditer(text):
        target = (m.group(1) or m.group(2)).split("#")[0]
        if re.match(r"[a-z]+://", target):
            continue
        out.append((md.parent / target).resolve())
    return out


def test_every_linked_image_exists():
    missing = [f"{md.relative_to(ROOT)} -> {p.relative_to(ROOT) if p.is_relative_to(ROOT) else p}"
               for md in doc_files() for p in linked_images(md) if not p.is_file()]
    assert not missing, "linked images that do not exist:\n" + "\n".join(missing)


def test_every_figure_in_docs_is_linked():
    linked = {p for md in doc_files() for p in linked_images(md)}
    unlinked = [p.name for p in sorted(DOCS.glob("*.png")) if p.resolve() not in linked]
    assert not unlinked, "docs/*.png linked from no doc (README.md, docs/*.md): " + ", ".join(unlinked)


LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(md: Path) -> set[str]:
    out, seen, fenced = set(), {}, False
    for line in md.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
        m = None if fenced else re.match(r"^#{1,6} (.*)", line)
        if m:
            s = slug(m[1])
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out


def test_every_link_between_docs_reaches_its_file_and_section():
    broken = []
    for md in doc_files():
        for m in LINK.finditer(md.read_text(encoding="utf-8")):
            target = m[1]
            if re.match(r"[a-z]+:", target):
                continue
            path, _, section = target.partition("#")
            dest = (md.parent / path).resolve() if path else md
            if not dest.exists():
                broken.append(f"{md.relative_to(ROOT)} -> {target} (no such file)")
            elif section and dest.suffix == ".md" and section not in anchors(dest):
                broken.append(f"{md.relative_to(ROOT)} -> {target} (no such section)")
    assert not broken, "\n".join(broken)


# ---------------------------------------------------------------------------------------------------------------
# (b) README's headline figures are results.md's

def md_tables(text: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """Every pipe table of a markdown text: (the heading above it, its header cells, its rows' cells)."""
    tables, heading, lines, fenced = [], "", text.splitlines(), False
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            fenced = not fenced
        if fenced:
            i += 1
            continue
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        if line.startswith("|") and i + 1 < len(lines) and re.match(r"^\|[\s:|-]+\|\s*$", lines[i + 1]):
            header = cells(line)
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(cells(lines[i]))
                i += 1
            tables.append((heading, header, rows))
            continue
        i += 1
    return tables


def cells(line: str) -> list[str]:
    return [clean(c) for c in line.strip().strip("|").split("|")]


def clean(cell: str) -> str:
    """A cell as a number reads: no bold, no padding; an empty cell and "-" are the same (no figure)."""
    c = re.sub(r"\s+", " ", cell.replace("**", "").replace("`", "")).strip()
    return "" if c in ("-", "—") else c


def table_under(text: str, heading: str, must_have: str) -> tuple[list[str], list[list[str]]]:
    found = [(h, rows) for title, h, rows in md_tables(text) if title == heading and must_have in h]
    assert len(found) == 1, f"expected one table under {heading!r} with a {must_have!r} column, found {len(found)}"
    return found[0]


def pick(header: list[str], rows: list[list[str]], where: dict[str, str]) -> dict[str, str]:
    hits = [dict(zip(header, r)) for r in rows if all(dict(zip(header, r)).get(k) == v for k, v in where.items())]
    assert len(hits) == 1, f"expected one row where {where}, found {len(hits)}"
    return hits[0]


T1 = "Table 1: Multi-task and task-specific model — held-out test set"
T2 = "Table 2: Robustness of MSRnet in complex scenes (Inception V3 with SSP, trained on simple scenes) — held-out test set"
T3 = ("Table 3: Performance of different public feature extractors (trained and tested on simple scenes) — "
      "held-out test set")
PHYSICS = "MSRnet and the floor, in closed loop to the end of the task"
BC_SIMPLE, BC_COMPLEX = "Simple scenes", "Complex scenes"

# README's headline rows, each with the results.md table and row it is copied from
GRID_ROWS = {
    "MSRnet (simple)": (T1, {"": "MSRnet"}),
    "MSRnet without SSP (simple)": (T1, {"": "MSRnet without SSP"}),
    "MSRnet trained on simple (complex)": (T2, {"": "Complex scenes"}),
    "MSRnet fine-tuned on complex (complex)": (T2, {"": "Complex scenes + fine-tune"}),
    "Darknet53 without SSP (simple)": (T3, {"": "Darknet53"}),
    "VGG16 without SSP (simple; ours with BatchNorm, pooled)": (T3, {"": "Vgg16 (BatchNorm, pooled)"}),
    "per-task-mean floor (simple)": (T1, {"": "per-task mean (floor)"}),
    "per-task-mean floor (complex)": (T2, {"": "per-task mean (floor), complex"}),
    "labels in closed loop: the ceiling (simple)": (T1, {"": "labels, closed loop (ceiling)"}),
}
PHYSICS_ROWS = {
    "MSRnet, one train --profile cpu (simple + complex)": (PHYSICS, {"": "MSRnet, overall"}),
    "per-task-mean floor (simple + complex)": (PHYSICS, {"": "floor, overall"}),
    "labels in closed loop: the ceiling (simple + complex)": (PHYSICS, {"": "labels, closed loop (ceiling)"}),
    "MSRnet, goal + scripted approach, 300 demos a task (simple)":
        (BC_SIMPLE, {"demos a task": "300", "policy": "MSRnet (goal + scripted approach)"}),
    "BC not told the task, 300 demos a task (simple)":
        (BC_SIMPLE, {"demos a task": "300", "policy": "BC, not told the task"}),
    "MSRnet, goal + scripted approach, 300 demos a task (complex)":
        (BC_COMPLEX, {"demos a task": "300", "policy": "MSRnet (goal + scripted approach)"}),
    "BC not told the task, 300 demos a task (complex)":
        (BC_COMPLEX, {"demos a task": "300", "policy": "BC, not told the task"}),
}
README_HEADLINE = "The headline result"


def readme_table(must_have: str) -> tuple[list[str], list[list[str]]]:
    return table_under(README.read_text(encoding="utf-8"), README_HEADLINE, must_have)


@pytest.mark.parametrize("must_have, sources, figures", [
    ("Pre-rate(4.5) % ours", GRID_ROWS, ("n", "Pre-rate(4.5) % ours", "Pre-rate(2.25) % ours")),
    ("task done (physics) %", PHYSICS_ROWS, ("task done (physics) %",)),
], ids=["tables-i-iii", "task-done"])
def test_readmes_headline_rows_are_the_results_tables_cells(must_have, sources, figures):
    header, rows = readme_table(must_have)
    results = RESULTS.read_text(encoding="utf-8")
    labels = [r[0] for r in rows]
    assert sorted(labels) == sorted(sources), (
        f"README's headline rows {labels} are not the rows whose sources this test knows {sorted(sources)}: "
        "name the results.md row a new row comes from here")
    for row in rows:
        mine = dict(zip(header, row))
        heading, where = sources[row[0]]
        theirs_header, theirs_rows = table_under(results, heading, figures[-1])
        theirs = pick(theirs_header, theirs_rows, where)
        shared = [c for c in header[1:] if c in theirs_header]
        assert all(f in shared for f in figures if f in theirs_header), (row[0], shared)
        assert any(f in shared for f in figures), f"{row[0]}: no figure column in common with {heading!r}"
        for col in shared:
            assert mine[col] == theirs[col], (
                f"README's {row[0]!r}, {col!r}: {mine[col]!r} but results.md ({heading!r}) says {theirs[col]!r}")


QUICKSTART = "The quickstart's recipe"


def test_readmes_quickstart_figures_are_the_results_tables():
    """The README's spread and printed figure are results.md's rows of the Makefile's recipe, at its thread count."""
    make = (ROOT / "Makefile").read_text(encoding="utf-8")
    threads = re.search(r"^QS_THREADS := OMP_NUM_THREADS=(\d+)$", make, re.M)
    recipe = re.search(r"^QS_TRAIN := --scenes simple --profile cpu (.*) --precision fp32$", make, re.M)
    assert threads and recipe, "the Makefile's QS_THREADS and QS_TRAIN"
    header, rows = table_under(RESULTS.read_text(encoding="utf-8"), QUICKSTART, "threads")
    col = "Pre-rate(4.5) %"
    own = f"{recipe[1]} (the quickstart)"
    assert any(r[0] == own for r in rows), f"results.md has no row {own!r} for the Makefile's recipe"
    runs = [r for r in rows if r[0] in (own, "the quickstart")]
    assert {dict(zip(header, r))["threads"] for r in runs} == {threads[1]}, "the quickstart's rows at its threads"
    rates = [float(dict(zip(header, r))[col].split()[0]) for r in runs]
    floor = pick(header, rows, {"recipe": "per-task-mean floor (same demos)"})[col]
    readme = README.read_text(encoding="utf-8")
    m = re.search(r"(\d+\.\d)-(\d+\.\d)% over (\w+) training seeds", readme)
    assert m, "README gives the quickstart's spread as 'A-B% over N training seeds'"
    words = {"two": 2, "three": 3, "four": 4, "five": 5, "six": 6}
    assert (float(m[1]), float(m[2]), words.get(m[3])) == (min(rates), max(rates), len(rates)), (m[0], rates)
    mean = re.search(r"mean (?:about )?(\d+(?:\.\d)?)%", readme[m.start():m.start() + 300])
    assert mean and abs(float(mean[1]) - sum(rates) / len(rates)) <= 0.5, (mean and mean[0], rates)
    assert f"floor {floor.split()[0]}% [{floor.split('[')[1]}" in readme, f"README's quickstart floor is {floor}"
    printed = pick(header, rows, {"recipe": own, "seed": "0"})[col]
    m = re.search(r"printed Pre-rate\(4\.5\) (\d+\.\d)% (\[[\d.]+, [\d.]+\])", readme)
    assert m and f"{m[1]} {m[2]}" == printed, f"README says make quickstart printed {m and m[0]!r}; results.md: {printed}"
    assert recipe[1] in readme, f"the README names the quickstart's recipe as the Makefile runs it: {recipe[1]}"


def test_every_results_section_opens_with_its_command_date_and_machine():
    """results.md's sections were measured on different CPUs, where `--precision auto` differs: each says which."""
    sections = re.split(r"^## ", RESULTS.read_text(encoding="utf-8"), flags=re.M)[1:]
    assert sections, "results.md has no sections"
    for sec in sections:
        title, body = sec.split("\n", 1)
        opening = body.strip().split("\n\n", 1)[0]
        line = " ".join(opening.split()) if opening.startswith("**Measured:**") else ""
        missing = [what for what, rx in [("the command", r"`[^`]+`"), ("the date", r"\b20\d\d-\d\d-\d\d\b"),
                                         ("the cores", r"\b\d+ cores\b"), ("AVX-512-BF16/AMX", r"AVX"),
                                         ("the torch version", r"\btorch \d+\.\d+"),
                                         ("the precision", r"\bfp32\b|\bbf16\b|--precision auto\b")]
                   if not re.search(rx, line)]
        assert not missing, f"results.md, {title!r}: its opening '**Measured:** ...' line lacks {', '.join(missing)}"


# ---------------------------------------------------------------------------------------------------------------
# (c) no tracker references, no notes about who worked when

# Tracker references: "issue 39", "issues 39 and 41", "issue #41", "(issue: views)", "the targets", a bare
# "#41" in prose, the tracker itself (multiprocessing's "resource tracker" is not one), a closing note, a stop.
TRACKER = re.compile(
    r"\bissues? ?#?\d+|\bissue:|\b(?:the|this|that) issue'?s?\b|(?<![\w&/#=\"'])#\d{1,4}\b(?![\w-])"
    r"|(?<!resource )\btracker\b|\bclosing note\b|\bstop \d+\b", re.IGNORECASE)
# Session talk: a session as a stretch of someone's work ("this session", "the next session", "second session's",
# "earlier sessions"). The word alone is the trainer's `Session` and pytest's session fixtures, which are allowed.
SESSION = re.compile(
    r"\b(?:this|that|next|previous|last|earlier|later|another|first|second|third|fourth|fifth"
    r"|sixth|seventh|eighth|ninth|tenth) sessions?(?:'s)?\b(?! fixture)|\bsessions\b(?! fixture)", re.IGNORECASE)
# A run made or ordered by someone, not by a command a reader can run.
BY_HAND = re.compile(r"\bscheduled by hand\b|\bstarted by hand\b|\bpatching the model\b", re.IGNORECASE)
PATTERNS = {"tracker reference": TRACKER, "session talk": SESSION, "work done by hand": BY_HAND}


def code_files() -> list[Path]:
    seen, out = set(), []
    for d in CODE_DIRS:
        for p in sorted((ROOT / d).rglob("*")):
            if p.suffix not in (".py", ".toml", ".md") or not p.is_file() or "__pycache__" in p.parts:
                continue
            real = p.resolve()
            if real not in seen:
                seen.add(real)
                out.append(p)
    # this file quotes the phrases it looks for, as its patterns' examples
    return [p for p in out if p.resolve() != Path(__file__).resolve()] + [ROOT / "Makefile"]


def prose_of(path: Path) -> list[tuple[int, str]]:
    """(line, text) of what a reader reads as prose: a markdown file whole; a Python file's comments and
    docstrings; a Makefile's or TOML file's comments."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".md":
        return list(enumerate(text.splitlines(), 1))
    if path.suffix == ".py":
        out = [(t.start[0], t.string) for t in tokenize.generate_tokens(io.StringIO(text).readline)
               if t.type == tokenize.COMMENT]
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                doc = ast.get_docstring(node, clean=False)
                if doc is not None:
                    first = node.body[0].lineno
                    out += [(first + i, line) for i, line in enumerate(doc.splitlines())]
        return out
    return [(i, line[line.index("#"):]) for i, line in enumerate(text.splitlines(), 1) if "#" in line]


def offences(path: Path) -> list[str]:
    out = []
    lines = prose_of(path)
    # a phrase may break across lines: read each line joined to the next
    for (n, line), (_, nxt) in zip(lines, lines[1:] + [(0, "")]):
        joined = line.rstrip() + " " + nxt.lstrip().lstrip("#").lstrip()
        for what, rx in PATTERNS.items():
            for m in rx.finditer(joined):
                if m.start() < len(line.rstrip()):
                    out.append(f"{path.relative_to(ROOT)}:{n}: {what}: {m[0]!r} in {line.strip()[:100]!r}")
    return out


@pytest.mark.parametrize("kind", ["docs", "code"])
def test_no_tracker_references_or_session_talk(kind: str):
    files = doc_files() if kind == "docs" else code_files()
    found = [o for f in files for o in offences(f)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("phrase, what", [
    ("as issue 39 asks", "tracker reference"), ("see #41 for why", "tracker reference"),
    ("(issue: views)", "tracker reference"), ("against the issue's targets", "tracker reference"),
    ("the tracker says so", "tracker reference"), ("the next session should time it", "session talk"),
    ("the previous session's probe", "session talk"), ("left for later sessions", "session talk"),
    ("runs scheduled by hand", "work done by hand"), ("made by patching the model in a script", "work done by hand"),
])
def test_the_patterns_catch_what_they_name(phrase: str, what: str):
    assert PATTERNS[what].search(phrase), phrase


@pytest.mark.parametrize("phrase", [
    "the run's `Session` (its `Algorithm` included)", "a session fixture is already once", "goal_session",
    "multiprocessing's resource tracker reports the pool's semaphores", "results.md#the-quickstarts-recipe",
    "colour #0a7d6e", "the session that runs it", "Table 3, III-A", "a 2-core machine",
])
def test_the_patterns_leave_legitimate_uses_alone(phrase: str):
    assert not any(rx.search(phrase) for rx in PATTERNS.values()), phrase


# ---------------------------------------------------------------------------------------------------------------
# (d) README's length and its glossary

GLOSSARY = ("Pre-rate", "Rea-rate", "floor", "ceiling", "SSP", "TCP", "FK", "IK", "CM", "profile", "grid",
            "study epochs")


def test_readme_is_under_200_lines():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n < 200, f"README.md has {n} lines"


def test_readme_opens_with_its_two_commands():
    top = "\n".join(README.read_text(encoding="utf-8").splitlines()[:15])
    assert re.search(r"^make quickstart\b", top, re.M) and re.search(r"^make test\b", top, re.M), top


@pytest.mark.parametrize("term", GLOSSARY)
def test_the_glossary_defines_each_term_in_readmes_first_80_lines(term: str):
    head = README.read_text(encoding="utf-8").splitlines()[:80]
    entry = re.compile(r"^\s*[-*] \*\*([^*]+)\*\*")
    defined = [m[1] for line in head if (m := entry.match(line))]
    assert any(re.search(rf"(?<![\w-]){re.escape(term)}(?![\w-])", d, re.IGNORECASE) for d in defined), (
        f"{term!r} has no glossary entry ('- **{term}** ...') in README's first 80 lines; entries: {defined}")
