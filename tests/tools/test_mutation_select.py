"""tools/mutation_select.py: which tests a mutant runs (a missed test would fake a survivor's
kill or, worse, let a killable mutant pass as killed-by-nobody)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import mutation_select as ms

SOURCE = """\
LIMIT = 3


def f(x: int) -> int:
    if x > LIMIT:
        return (
            x - 1
        )
    try:
        return x + 1
    except ValueError:
        return 0
"""
ORDERED = ["tests/a.py::t1", "tests/a.py::t2", "tests/b.py::t3[x y]", "tests/b.py::t4"]


def entry(lines: dict[int, list[str]]) -> dict:
    return {"source": SOURCE, "lines": {str(k): v for k, v in lines.items()}}


def mutate(line: int, old: str, new: str) -> str:
    rows = SOURCE.splitlines(keepends=True)
    assert old in rows[line - 1]
    rows[line - 1] = rows[line - 1].replace(old, new)
    return "".join(rows)


def test_a_body_line_runs_only_the_tests_that_execute_it_in_run_order() -> None:
    e = entry({10: ["tests/b.py::t4|run", "tests/a.py::t1|run"], 5: ["tests/a.py::t2|run"]})
    assert ms.select(e, ORDERED, mutate(10, "+", "-")) == ["tests/a.py::t1", "tests/b.py::t4"]


def test_an_inner_line_of_a_multiline_statement_takes_the_whole_statements_tests() -> None:
    # coverage may record the statement's first line only; the mutation is on its third
    e = entry({6: ["tests/b.py::t3[x y]|run"]})
    assert ms.select(e, ORDERED, mutate(7, "-", "+")) == ["tests/b.py::t3[x y]"]


def test_a_line_run_at_import_runs_the_whole_selection() -> None:
    assert ms.select(entry({1: [""]}), ORDERED, mutate(1, "3", "4")) is None


def test_a_line_run_in_a_fixture_set_up_runs_every_test_of_that_file() -> None:
    e = entry({5: ["tests/b.py::t4|setup"]})
    assert ms.select(e, ORDERED, mutate(5, ">", ">=")) == ["tests/b.py::t3[x y]", "tests/b.py::t4"]


def test_an_except_clause_is_its_own_statement_and_a_header_excludes_its_body() -> None:
    e = entry({11: ["tests/a.py::t2|run"], 12: ["tests/a.py::t1|run"], 9: ["tests/b.py::t4|run"]})
    assert ms.select(e, ORDERED, mutate(11, "ValueError", "KeyError")) == ["tests/a.py::t2"]


def test_a_statement_no_test_executes_selects_nothing() -> None:
    assert ms.select(entry({}), ORDERED, mutate(10, "+", "-")) == []


def test_main_reports_not_covered_and_exits_0(tmp_path: Path, monkeypatch, capsys) -> None:
    (tmp_path / "m.py").write_text(mutate(10, "+", "-"))
    mapping = tmp_path / "map.json"
    mapping.write_text(ms.json.dumps({"tests": ORDERED, "files": {"m.py": entry({})}}))
    monkeypatch.chdir(tmp_path)
    assert ms.main([str(mapping), "pytest"]) == 0
    assert capsys.readouterr().out.startswith(ms.NOT_COVERED)


def test_changed_lines_of_a_deletion_and_an_insertion() -> None:
    assert ms.changed_lines("a\nb\nc\n", "a\nc\n") == {2}
    assert ms.changed_lines("a\nb\n", "a\nx\nb\n") == {1, 2}
