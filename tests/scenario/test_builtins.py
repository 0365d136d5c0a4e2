"""Built-in scenarios: each resolves, paper-field is the paper's path bit for bit, and the
resolved scenario.toml gives the same scenario back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.reference import paper_field
from scenario import Scenario, builtin_names, load_scenario
from sil.cli import main

BUILTINS = (
    "curved-track",
    "narrow-rows",
    "paper-field",
    "paper-field-realistic",
    "paper-field-realistic-no-hitch",
    "pole-field",
    "pond-field",
)
ARRAYS = ("t", "xy", "yaw", "speed", "s", "labels", "segment_index")


def test_the_builtins_are_listed(capsys: pytest.CaptureFixture[str]) -> None:
    assert builtin_names() == BUILTINS
    assert main(["scenarios"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == list(BUILTINS)


def test_paper_field_is_the_papers_path_bit_for_bit() -> None:
    ours, paper = load_scenario("paper-field").reference(0.1), paper_field()
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(ours, name), getattr(paper, name), err_msg=name)
    assert len(ours.segments) == len(paper.segments)


@pytest.mark.parametrize("name", BUILTINS)
def test_each_builtin_resolves_and_round_trips(name: str, tmp_path: Path) -> None:
    scenario = load_scenario(name)
    reference = scenario.reference(0.1)
    assert len(reference) > 100 and np.all(np.isfinite(reference.xy))
    assert np.max(np.abs(np.diff(reference.yaw))) < 0.1
    again = Scenario.from_file(scenario.write(tmp_path / "scenario.toml"))
    assert again.resolved() == scenario.resolved()
    for array in ARRAYS:
        np.testing.assert_array_equal(
            getattr(again.reference(0.1), array), getattr(reference, array)
        )


def test_builtin_features() -> None:
    pond = load_scenario("pond-field")
    assert pond.spec.field.origin_lonlat is not None and len(pond.field.interiors) == 1
    assert not pond.field.convex_hull.equals(pond.field.buffer(0))  # non-convex
    narrow = load_scenario("narrow-rows")
    assert narrow.spec.path.working_width < 2 * narrow.min_radius
    assert len(load_scenario("pole-field").nmpc_config().obstacles) == 2
    assert load_scenario("curved-track").coverage is None


def test_check_prints_the_resolved_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["scenario", "check", "pond-field"]) == 0
    out = capsys.readouterr()
    path = tmp_path / "resolved.toml"
    path.write_text(out.out)
    assert Scenario.from_file(path).resolved() == load_scenario("pond-field").resolved()
    assert "samples" in out.err
    assert main(["scenario", "show", "narrow-rows", "--out", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig" / "narrow-rows.png").stat().st_size > 10_000


def test_the_controllers_own_paper_field_matches_the_builtin() -> None:
    """`tractor-sil controller --scenario paper-field` skips the file: both must agree."""
    from controller.config import NmpcConfig

    assert load_scenario("paper-field").nmpc_config() == NmpcConfig(
        model="trailer", solver="fast", N=60, reference="time"
    )
