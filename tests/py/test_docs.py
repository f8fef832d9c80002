"""The docs point at things that exist (CTest docs.links). In README.md, docs/*.md, RELIABILITY.md,
BENCHMARKS.md and scenarios/README.md:

- every relative Markdown link and image resolves to a file or folder of the repository, and its
  #anchor, if any, to a heading of the file it points at (GitHub's heading ids);
- every repository path named in the text, in backticks or not (a word that starts with one of
  the repository's top-level folders, such as common/include/bsw/link.hpp or scripts/test.sh),
  exists; a glob (tests/py/*.py) must match something. Paths under build/, runs/ or another
  folder the repository does not hold are not checked; neither are bare file names
  (link.hpp), which is how a doc names a file that does not exist yet.

Run: /usr/bin/python3 -B -m pytest tests/py/test_docs.py (no build needed)."""
import glob
import re
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[2]

DOCS = ["README.md", "RELIABILITY.md", "BENCHMARKS.md", "scenarios/README.md"] + sorted(
    str(p.relative_to(SOURCE)) for p in (SOURCE / "docs").glob("*.md"))

# The repository's own top-level folders and files: a path in the text starts with one of them.
TOP = ("agent", "leader", "monitor", "idl", "common", "sim", "scenarios", "scripts", "tests", "docs", "cmake", ".ci")
ROOT_FILES = ("README.md", "RELIABILITY.md", "BENCHMARKS.md", "CMakeLists.txt")

LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
PATH = re.compile(r"(?<![\w./\-~$])((?:%s)/[\w.+*\-/]*[\w*/])" % "|".join(re.escape(t) for t in TOP))
ROOT = re.compile(r"(?<![\w./\-])(%s)(?![\w/])" % "|".join(re.escape(f) for f in ROOT_FILES))
FENCE = re.compile(r"^\s*(```|~~~)")


def slug(heading):
    """GitHub's id of a heading: lower case, punctuation dropped but - and _, spaces to -."""
    text = re.sub(r"`|\*\*|\*|\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip()).lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(text):
    """The ids of a Markdown file's headings (outside code fences), with GitHub's -1, -2 for repeats."""
    ids, seen, fenced = set(), {}, False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        m = None if fenced else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            ids.add(base if n == 0 else f"{base}-{n}")
    return ids


def problems_of(doc, text, source=SOURCE):
    """Every link and path of `text` (the file `doc`, relative to `source`) that does not resolve."""
    problems = []
    here = (source / doc).parent
    for lineno, line in enumerate(text.splitlines(), 1):
        for target in LINK.findall(line):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):   # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            if not path:
                if anchor not in anchors(text):
                    problems.append(f"{doc}:{lineno}: link {target}: no heading #{anchor} in {doc}")
                continue
            resolved = (here / path).resolve()
            if not resolved.exists():
                problems.append(f"{doc}:{lineno}: link {target}: {path} does not exist")
            elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved.read_text()):
                problems.append(f"{doc}:{lineno}: link {target}: no heading #{anchor} in {resolved.relative_to(source)}")
        prose = re.sub(r"\]\([^)\s]+", "](", line)   # link targets are checked above, as links
        for name in PATH.findall(prose) + ROOT.findall(prose):
            name = name.split("::")[0]
            if "*" in name:
                if not glob.glob(str(source / name)):
                    problems.append(f"{doc}:{lineno}: {name}: matches no file")
            elif not (source / name).exists():
                problems.append(f"{doc}:{lineno}: {name}: no such file or folder")
    return problems


@pytest.mark.parametrize("doc", DOCS)
def test_every_link_and_path_resolves(doc):
    assert (SOURCE / doc).is_file(), f"{doc} is missing"
    problems = problems_of(doc, (SOURCE / doc).read_text())
    assert not problems, "\n".join(problems)


def test_the_checker_finds_what_is_broken(tmp_path):
    # The test must be able to fail: a broken link, a missing anchor, a missing path and a glob
    # that matches nothing are each found, and what exists is not.
    (tmp_path / "docs").mkdir()
    (tmp_path / "scripts").mkdir()
    (tmp_path / "scripts" / "test.sh").write_text("")
    (tmp_path / "docs" / "a.md").write_text("# Title\n\n## Run policy\n")
    text = "\n".join([
        "[fine](docs/a.md#run-policy) and `scripts/test.sh` and [up](#title)",
        "[broken](docs/nothere.md) [anchor](docs/a.md#no-such-heading)",
        "see scripts/gone.sh, and `tests/py/*.py`; build/sim/bsw_simulate and link.hpp are not checked",
        "# Title",
    ])
    found = problems_of("README.md", text, source=tmp_path)
    assert len(found) == 4, found
    assert any("docs/nothere.md does not exist" in p for p in found)
    assert any("no heading #no-such-heading" in p for p in found)
    assert any("scripts/gone.sh: no such file" in p for p in found)
    assert any("tests/py/*.py: matches no file" in p for p in found)


def test_the_docs_count_of_dds_cases_is_tests_cmakelists():
    # docs/testing.md states how many DDS cases there are and which domains they take; a count
    # that goes stale misleads whoever moves the domains.
    cmake = (SOURCE / "tests" / "CMakeLists.txt").read_text()
    cases = re.search(r"set\(bsw_cases(.*?)\)", cmake, re.S).group(1).split()
    testing = (SOURCE / "docs" / "testing.md").read_text()
    n = len(cases)
    assert f"the {n} DDS cases take 101-{100 + n}" in testing, f"tests/CMakeLists.txt has {n} DDS cases"
    assert f"flight the next, {101 + n}" in testing
