"""Per-mutant test selection for tools/mutation: run only the tests that execute the mutated code.

The selection's tests are run once unmutated under coverage.py with one dynamic context per test
(pytest-cov `--cov-context=test`); `write_map` turns that into a map from each line of the module
to the tests that execute it. Per mutant, cosmic-ray runs `python tools/mutation_select.py MAP`
in the scratch tree: it diffs the mutated module against the pristine text kept in the map, takes
the statements the changed lines belong to, and runs (`os.execv`, same `-x` pytest command) only
the tests that execute one of their lines. Three rules keep the selection from missing a test:

- a line executed outside any test (module import, collection, parametrize arguments) runs the
  whole selection: the mutant changes what every test imports;
- a line executed in a test's set-up or tear-down runs every test of that test's file: a
  module-scoped fixture computed there is shared by the whole file;
- a changed line outside every statement (none is expected) runs the whole selection.

A mutant on a statement no test executes runs nothing and survives, its output saying
`not covered`: it is reported, never counted as killed.
"""

from __future__ import annotations

import ast
import difflib
import json
import os
import sys
from pathlib import Path

NOT_COVERED = "not covered"
IMPORT = ""  # coverage.py's context outside any test
PHASES = ("|setup", "|run", "|teardown")


def test_of(context: str) -> tuple[str, str]:
    """(node id, phase) of a pytest-cov context such as `tests/a.py::test_b[x]|run`."""
    for phase in PHASES:
        if context.endswith(phase):
            return context[: -len(phase)], phase[1:]
    return context, "run"


def tests_reaching(contexts: list[str], ordered: list[str]) -> list[str] | None:
    """The tests to run for a line executed under `contexts`; None: the whole selection."""
    picked: set[str] = set()
    for context in contexts:
        if context == IMPORT:
            return None
        node, phase = test_of(context)
        if phase == "run":
            picked.add(node)
        else:  # a fixture set up here may be shared by every test of the file
            prefix = node.split("::", 1)[0] + "::"
            picked.update(test for test in ordered if test.startswith(prefix))
    return [test for test in ordered if test in picked]


def changed_lines(pristine: str, mutated: str) -> set[int]:
    """1-based lines of `pristine` that the mutation replaced, deleted or inserted next to."""
    old, new = pristine.splitlines(), mutated.splitlines()
    lines: set[int] = set()
    for tag, i1, i2, _, _ in difflib.SequenceMatcher(None, old, new, autojunk=False).get_opcodes():
        if tag == "equal":
            continue
        if i2 > i1:
            lines.update(range(i1 + 1, i2 + 1))
        else:  # pure insertion between lines i1 and i1 + 1
            lines.update(line for line in (i1, i1 + 1) if 1 <= line <= len(old))
    return lines


def own_lines(node: ast.stmt | ast.ExceptHandler) -> range:
    """Lines a statement executes itself: a compound statement's header, not its body."""
    first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])])
    body = getattr(node, "body", None)
    if isinstance(body, list) and body and isinstance(body[0], ast.stmt):
        return range(first, max(node.lineno, body[0].lineno - 1) + 1)
    return range(first, (node.end_lineno or node.lineno) + 1)


def statement_lines(source: str, lines: set[int]) -> set[int] | None:
    """Every line of the statements that own `lines`; None if a line belongs to no statement."""
    owners: dict[int, range] = {}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.stmt | ast.ExceptHandler):
            span = own_lines(node)
            for line in span:
                if line not in owners or len(span) < len(owners[line]):
                    owners[line] = span
    if any(line not in owners for line in lines):
        return None
    return {covered for line in lines for covered in owners[line]}


def select(entry: dict, ordered: list[str], mutated: str) -> list[str] | None:
    """Tests for one mutated file; None: the whole selection."""
    changed = changed_lines(entry["source"], mutated)
    if not changed:
        return []
    lines = statement_lines(entry["source"], changed)
    if lines is None:
        return None
    picked: set[str] = set()
    for line in lines:
        tests = tests_reaching(entry["lines"].get(str(line), []), ordered)
        if tests is None:
            return None
        picked.update(tests)
    return [test for test in ordered if test in picked]


def write_map(coverage_file: Path, tree: Path, files: list[str], ordered: list[str]) -> dict:
    """The line -> contexts map of `files` (relative to `tree`) from a coverage data file."""
    from coverage import CoverageData

    data = CoverageData(basename=str(coverage_file))
    data.read()
    measured = {Path(name).resolve(): name for name in data.measured_files()}
    entries = {}
    for rel in files:
        name = measured.get((tree / rel).resolve())
        by_line = data.contexts_by_lineno(name) if name else {}
        entries[rel] = {
            "source": (tree / rel).read_text(),
            "lines": {str(line): sorted(ctx) for line, ctx in by_line.items()},
        }
    return {"tests": ordered, "files": entries}


def main(argv: list[str]) -> int:
    """`mutation_select.py MAP PYTEST_ARGS...`: run the tests that reach this tree's mutation."""
    mapping = json.loads(Path(argv[0]).read_text())
    command = argv[1:]
    ordered: list[str] = mapping["tests"]
    picked: set[str] = set()
    for rel, entry in mapping["files"].items():
        tests = select(entry, ordered, Path(rel).read_text())
        if tests is None:
            picked = set(ordered)
            break
        picked.update(tests)
    if not picked:
        print(f"{NOT_COVERED}: no test of the selection executes the mutated statement")
        return 0
    chosen = [test for test in ordered if test in picked]
    print(f"{len(chosen)} of {len(ordered)} tests execute the mutated statement", flush=True)
    os.execv(command[0], [*command, *chosen])
    return 1  # not reached


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
