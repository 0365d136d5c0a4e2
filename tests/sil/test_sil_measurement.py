"""The plant publishes the state it measures: optionally late (latency) and noisy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from scipy.stats import chi2, norm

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
    """Sample std within the chi-square band that a correct σ leaves with probability 1 - 1e-6
    (family-wise over the six states), and zero mean within the matching normal band."""
    steps = 150
    out = tmp_path / "noisy"
    std = np.array((0.01, 0.01, 0.002, 0.002, 0.002, 0.002))
    run_sil(RunConfig(out=out, steps=steps, noise_std=tuple(std), progress=False))
    error = _published(out) - np.load(out / "trajectory.npz")["state"]
    alpha = 1e-6 / (2 * len(std))  # per side, per state
    df = steps - 1
    low, high = np.sqrt(chi2.ppf([alpha, 1 - alpha], df) / df)  # about 0.70 and 1.33
    ratio = error.std(axis=0, ddof=1) / std
    assert np.all((low < ratio) & (ratio < high)), (ratio, low, high)
    mean_band = norm.ppf(1 - alpha) * std / np.sqrt(steps)
    assert np.all(np.abs(error.mean(axis=0)) < mean_band), error.mean(axis=0)
