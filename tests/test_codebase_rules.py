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


def _bound_names(body) -> set:
    """The names a module's top level binds (definitions, assignments, imports; inside if/try blocks too)."""
    import ast

    names = set()
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, (ast.If, ast.Try, ast.With, ast.For)):
            names |= _bound_names(node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", []))
            for handler in getattr(node, "handlers", []):
                names |= _bound_names(handler.body)
    return names


def test_every_module_declares_what_it_exports():
    """Each module says what it supports (``__all__``, a literal list), and each name listed is bound there; a
    package's lazy ``__getattr__`` may list the names it imports on first use."""
    import ast

    bad = {}
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text())
        decl = [n for n in tree.body if isinstance(n, (ast.Assign, ast.AnnAssign)) and "__all__" in ast.dump(n)]
        rel = str(path.relative_to(SRC))
        if not decl:
            bad[rel] = "no __all__"
            continue
        try:
            listed = ast.literal_eval(decl[0].value)
        except ValueError:
            continue  # built from a table (e.g. the package's lazy names): checked by tests/test_api.py
        lazy = any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in tree.body)
        missing = [name for name in listed if name not in _bound_names(tree.body)]
        if missing and not lazy:
            bad[rel] = f"lists names it does not bind: {missing}"
    assert not bad, bad


COMPILER_RUN = re.compile(r"\bsubprocess\b|\bshutil\.which\b")


def test_the_c_compiler_is_called_from_one_module():
    # the C in the loop, the FMU binary and its header probe compile through export/compiler.py (one set of
    # flags); another module that runs a tool or looks one up on PATH would be a second copy of it
    found = sorted(
        str(p.relative_to(SRC))
        for p in (SRC / "export").rglob("*.py")
        if p.name != "compiler.py" and COMPILER_RUN.search(p.read_text())
    )
    assert not found, f"modules under export/ that run a tool themselves (use export/compiler.py): {found}"
    assert COMPILER_RUN.search((SRC / "export" / "compiler.py").read_text())  # the rule finds what it looks for
