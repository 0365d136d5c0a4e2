"""The plant publishes the state it measures: optionally late (latency) and noisy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from sil.runner import RunConfig, run_sil

NAMES = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")


def _published(out: Path) -> np.ndarray:
    with (out / "run.mcap").open("rb") as fh:
        rows = [
            json.loads(m.data)
            for _, channel, m in make_reader(fh).iter_messages()
            if channel.topic == "plant/state"
        ]
    rows.sort(key=lambda r: r["seq"])
    return np.array([[r["state"][n] for n in NAMES] for r in rows])


def test_latency_publishes_the_state_k_steps_old(tmp_path: Path) -> None:
    out = tmp_path / "late"
    run_sil(RunConfig(out=out, steps=30, latency_steps=2, progress=False))
    true = np.load(out / "trajectory.npz")["state"]
    published = _published(out)
    assert np.array_equal(published[2:], true[:-2])
    assert np.array_equal(published[:2], true[[0, 0]])  # nothing older than the start


def test_noise_has_the_configured_spread(tmp_path: Path) -> None:
    out = tmp_path / "noisy"
    std = (0.01, 0.01, 0.002, 0.002, 0.002, 0.002)
    run_sil(RunConfig(out=out, steps=60, noise_std=std, progress=False))
    error = _published(out) - np.load(out / "trajectory.npz")["state"]
    measured = error.std(axis=0)
    assert np.all(measured > 0.5 * np.array(std)) and np.all(measured < 1.6 * np.array(std))
