"""The executables stay thin (issue: "one agent loop in the core"): the decisions live in common/,
and agent/, leader/ and monitor/ only move bytes and keep time. This checks the shape that says so:
no function in those folders longer than MAX_FUNCTION_LINES, agent/agent.cpp under
MAX_AGENT_LINES. A crude C++ reader suffices: comments and literals are blanked, then every brace
block opened at namespace or class level after a parameter list is a function."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAX_FUNCTION_LINES = 60
MAX_AGENT_LINES = 500
FOLDERS = ("agent", "leader", "monitor")

_TOKEN = re.compile(r'//[^\n]*|/\*.*?\*/|R"(?P<d>[^(]*)\(.*?\)(?P=d)"|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'', re.S)


def blank(text):
    """Comments and string or character literals replaced by spaces, newlines kept."""
    return _TOKEN.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


_NOT_FUNCTION = re.compile(r"^\s*(namespace|class|struct|union|enum|extern)\b|=\s*$")


def functions(text):
    """(name, first line, length in lines) of every function defined at namespace or class level."""
    code = blank(text)
    stack, found = [], []  # stack of (kind, line, head)
    head, line = "", 1
    for ch in code:
        if ch == "\n":
            line += 1
        if ch == "{":
            inside = any(kind == "fn" for kind, _, _ in stack)
            if inside:
                stack.append(("block", line, ""))
            elif ")" in head and not _NOT_FUNCTION.search(head.strip()) and not re.search(r"\b(namespace|class|struct)\b", head):
                stack.append(("fn", line, head))
            else:
                stack.append(("scope", line, head))
            head = ""
        elif ch == "}":
            if stack:
                kind, start, h = stack.pop()
                if kind == "fn":
                    name = re.findall(r"([~\w:]+)\s*\(", h)
                    found.append((name[0] if name else h.strip()[:40], start, line - start + 1))
            head = ""
        elif ch == ";":
            head = ""
        else:
            head += ch
    return found


def test_the_reader_finds_functions_and_their_lengths():
    text = 'namespace a {\nstruct S {\n  int f(int x) const {\n    if (x) { return 1; }\n    return "}" [0];\n  }\n};\n}\nint g() {\n  // }\n  return 0;\n}\n'
    assert functions(text) == [("f", 3, 4), ("g", 9, 4)]


@pytest.mark.parametrize("folder", FOLDERS)
def test_no_function_of_the_executables_is_longer_than_the_limit(folder):
    long = []
    for path in sorted(p for p in (ROOT / folder).iterdir() if p.suffix in (".cpp", ".hpp")):
        for name, start, length in functions(path.read_text()):
            if length > MAX_FUNCTION_LINES:
                long.append(f"{path.relative_to(ROOT)}:{start} {name}: {length} lines")
    assert not long, f"functions longer than {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


def test_the_agent_process_is_under_its_size():
    lines = len((ROOT / "agent" / "agent.cpp").read_text().splitlines())
    assert lines < MAX_AGENT_LINES, f"agent/agent.cpp has {lines} lines"
