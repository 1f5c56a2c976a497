"""Rules the whole tree is held to: no module over 600 lines, no issue number in the source, tests or docs
(history lives in git and CHANGELOG.md)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "dobtsmc"
MAX_LINES = 600
ISSUE = re.compile(r"(?<![A-Za-z])[Ii]ssues?[ _]?#?\d+")
TEXT = {".py", ".md", ".toml", ".txt", ".c", ".h", ".cfg", ".ini", ".yml", ".yaml"}


def _files(*tops: str):
    for top in tops:
        for path in sorted((ROOT / top).rglob("*")):
            if path.is_file() and path.suffix in TEXT and "__pycache__" not in path.parts:
                yield path


def test_no_module_is_over_600_lines():
    long = {str(p.relative_to(SRC)): n for p in SRC.rglob("*.py") if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines (split them by job): {long}"


def test_no_issue_number_in_source_tests_or_docs():
    found = []
    for path in [*_files("src", "tests", "docs", "benchmarks"), ROOT / "README.md"]:
        for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if ISSUE.search(line):
                found.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not found, "issue numbers (history belongs in git and CHANGELOG.md):\n" + "\n".join(found)


def test_the_rules_find_what_they_look_for():
    word = "iss" + "ue"  # not written out whole: this file would hold what it forbids
    assert ISSUE.search(f"see {word} 18") and ISSUE.search(f"{word.title()} 20's note") and ISSUE.search(f"_{word}_19")
    assert not ISSUE.search("a known issue with the tool") and not ISSUE.search("issues list")
