"""Side by side through the whole chain: today's controller vs the robust (sensed) one, ideal vs
realistic plant, without the hitch sensor, and GNSS trouble (float + dropout; a long loss)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from sil.realism import Realism, gnss_degraded, realistic
from sil.runner import RunConfig, run_sil

METRICS = ("ey_straight_mid_max", "ey_turn_max", "ex_max_settled")
BANDS = {"ey_straight_mid_max": 1.0, "ey_turn_max": 12.0, "ex_max_settled": 16.0}  # cm


@dataclass(frozen=True)
class Case:
    name: str
    scenario: str
    realism: Callable[[], Realism | None]


CASES = (
    Case("ideal plant, today's controller", "paper-field", lambda: None),
    Case(
        "realistic plant, today's controller (true state)",
        "paper-field-realistic",
        lambda: realistic().with_controller(False),
    ),
    Case("realistic plant, robust controller", "paper-field-realistic", realistic),
    Case(
        "realistic plant, robust controller without the speed feedforward",
        "paper-field-realistic",
        lambda: realistic(speed_feedforward=False),
    ),
    Case(
        "realistic, no hitch sensor (beta estimated)",
        "paper-field-realistic-no-hitch",
        lambda: realistic().without_hitch_sensor(),
    ),
    Case(
        "realistic + GNSS float 5-15 s + dropout 16-18 s",
        "paper-field-realistic",
        lambda: gnss_degraded(realistic(), (5.0, 15.0), (16.0, 18.0)),
    ),
    Case(
        "realistic + GNSS lost 8-20 s (controlled stop expected)",
        "paper-field-realistic",
        lambda: gnss_degraded(realistic(), (6.0, 8.0), (8.0, 20.0)),
    ),
)


def run_cases(out: Path, steps: int | None) -> list[dict]:
    rows = []
    for i, case in enumerate(CASES):
        config = RunConfig(
            out=out / f"case{i}",
            scenario=case.scenario,
            steps=steps,
            progress=False,
            realism=case.realism(),
        )
        result = run_sil(config)
        world = result.metrics["tracking"]["world"]
        row = {
            "case": case.name,
            "exit": result.exit_reason,
            **{k: None if world[k] is None else round(world[k] * 100, 2) for k in METRICS},
        }
        if "estimation" in result.metrics:
            est = result.metrics["estimation"]
            row["est_rms_y_cm"] = round(est["rms"]["y_t"] * 100, 2)
            row["est_max_beta_deg"] = round(est["max"]["beta"] * 57.29578, 3)
            row["rejected"] = est["rejected"]
        rows.append(row)
    return rows


def write_report(out: Path, rows: list[dict], steps: int | None) -> Path:
    (out / "realism.json").write_text(json.dumps(rows, indent=2) + "\n")
    _figure(rows, out / "realism_compare.png")
    span = "the whole field" if steps is None else f"{steps} steps"
    lines = [
        f"# Realism: today's controller vs the robust one ({span}, whole chain)",
        "",
        "| case | mid-row e_y | turn e_y | e_x settled | estimation rms y_t | max beta error | "
        "rejected | exit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [_cm(r[k], BANDS[k]) for k in METRICS]
        est = [
            f"{r['est_rms_y_cm']} cm" if "est_rms_y_cm" in r else "-",
            f"{r['est_max_beta_deg']} deg" if "est_max_beta_deg" in r else "-",
            ", ".join(f"{k} {v}" for k, v in r.get("rejected", {}).items()) or "-",
        ]
        lines.append(f"| {r['case']} | {' | '.join(cells)} | {' | '.join(est)} | {r['exit']} |")
    lines += ["", "![side by side](realism_compare.png)", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def _cm(value: float | None, band: float) -> str:
    if value is None:
        return "-"
    return f"{value} cm" if value < band else f"**{value} cm**"


def _figure(rows: list[dict], path: Path) -> None:
    fig, axes = plt.subplots(1, len(METRICS), figsize=(13, 4.5), sharey=True)
    labels = [r["case"] for r in rows]
    for ax, key in zip(axes, METRICS, strict=True):
        values = [min(r[key], 100.0) if r[key] is not None else 0.0 for r in rows]
        ax.barh(range(len(rows)), values, color="tab:blue")
        ax.axvline(BANDS[key], color="tab:red", lw=1, ls="--", label="paper band")
        ax.set_title(f"{key} (cm, capped at 100)")
        ax.set_yticks(range(len(rows)), labels, fontsize=8)
        ax.invert_yaxis()
        ax.grid(alpha=0.3, axis="x")
    axes[0].legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
