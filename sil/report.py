"""A short human-readable report of a run: the paper's bands, timing, link, exit."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sil.engagement import engagement_line
from sil.figures import write_figures

# The paper's published bands for the trailer-aware controller (metres).
BANDS = {
    "ey_straight_mid_max": 0.01,
    "ey_turn_max": 0.12,
    "ex_max_settled": 0.16,
}


def write_report(out: Path, metrics: dict[str, Any], config: Any) -> Path:
    model = "trailer-aware" if config.controller == "trailer" else "tractor-only"
    figures = write_figures(out, f"{config.scenario}: {model} NMPC through the whole loop")
    world, path = metrics["tracking"]["world"], metrics["tracking"]["path"]
    timing, link, exit_ = metrics["timing"], metrics["link"], metrics["exit"]
    lines = [
        f"# tractor-sil run: {config.scenario}, {config.controller} model, {config.solver} solver",
        "",
        f"Layout {config.layout}, {config.mode}; {metrics['steps']} steps; exit: **{exit_['reason']}** "
        f"(ECU {exit_['ecu_state']}, {exit_['ecu_exit_code']}).",
        "",
        "| trailer error | measured | paper band |",
        "|---|---|---|",
    ]
    for key, band in BANDS.items():
        value = world.get(key)
        verdict = "" if value is None else ("ok" if value < band else "**outside**")
        lines.append(f"| {key} | {_cm(value)} | < {100 * band:.0f} cm {verdict} |")
    lines += [
        f"| ey_straight_max | {_cm(world.get('ey_straight_max'))} | |",
        f"| ex_max | {_cm(world.get('ex_max'))} | |",
        f"| cross_track_straight_max | {_cm(path.get('cross_track_straight_max'))} | |",
        f"| cross_track_turn_max | {_cm(path.get('cross_track_turn_max'))} | |",
        f"| along_track_max | {_cm(path.get('along_track_max'))} | |",
        "",
        f"Solve time (ms): median {_ms(timing['solve_ms']['median'])}, p95 {_ms(timing['solve_ms']['p95'])}, "
        f"p99 {_ms(timing['solve_ms']['p99'])}, max {_ms(timing['solve_ms']['max'])}; "
        f"non-tracking commands: {timing['failures']}; real-time factor ×{timing['realtime_factor']:.1f}.",
        "",
        f"CAN: {link['frames_sent']} frames sent by the gateway, {link['frames_received']} received by the "
        f"ECU, {link['frames_rejected']} rejected, {link['deadline_misses']} deadline misses.",
        "",
        engagement_line(metrics.get("engagement")),
        "",
        *_identification_lines(metrics.get("identification")),
        "Figures: " + ", ".join(f"[{p.name}]({p.name})" for p in figures),
        "",
        "Files: metrics.json, trajectory.csv/.npz, can.log (candump), can.blf, run.mcap (Foxglove).",
    ]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return report


def _identification_lines(identification: dict | None) -> list[str]:
    """The servo lags fitted to the measured gamma, phi responses (realistic sensors)."""
    if not identification:
        return []
    parts = []
    for lag, fit in identification.items():
        if fit["tau_s"] is None:
            parts.append(f"{lag} not identifiable ({fit['samples']} readings, too little steering)")
        else:
            parts.append(f"{lag} = {fit['tau_s']:.3f} s (residual {fit['rms_deg']:.3f} deg)")
    return [f"Servo lags identified from the measured responses: {'; '.join(parts)}.", ""]


def _cm(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.2f} cm"


def _ms(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"
