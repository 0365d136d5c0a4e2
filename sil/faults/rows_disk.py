"""Fault rows on the output folder: read-only, too small, and filling up during the run. Each
runs `tractor-sil run` as a child process in its own mount namespace (`unshare -m`, needs root) on
a private tmpfs: mounted read-only; so small (96 KiB) that the run is refused before it starts;
or large enough to start, then filled by another writer once the run is under way (a real
ENOSPC in the middle of the run)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from sil.faults.common import Row

TINY_TMPFS = "96k"
ROOMY_TMPFS = "32m"  # passes the run's free-space check for 200 steps, then gets filled
# Waits for the run to create its MCAP file (after the space check), then fills the disk.
FILLER = "while [ ! -f {d}/run/run.mcap ]; do sleep 0.02; done; cat /dev/zero > {d}/filler"


def _run_on_tmpfs(
    mount_dir: Path, options: str, steps: int, *, fill: bool = False
) -> subprocess.CompletedProcess[str]:
    mount_dir.mkdir(parents=True, exist_ok=True)
    run = f"{sys.executable} -m sil.cli run --steps {steps} --no-progress --out {mount_dir}/run"
    filler = f"({FILLER.format(d=mount_dir)}) 2>/dev/null & " if fill else ""
    script = f"mount -t tmpfs -o {options} tmpfs {mount_dir} && {filler}{run}; rc=$?; "
    script += f"ls -l {mount_dir}/run 2>/dev/null; exit $rc"
    return subprocess.run(
        ["unshare", "-m", "bash", "-c", script],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=Path(__file__).resolve().parents[2],
        check=False,
    )


def _unavailable(row: Row) -> Row | None:
    if shutil.which("unshare") is None:
        row.observed = {"error": "unshare not found: cannot make a private tmpfs"}
        return row
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True, check=False)
    if probe.returncode != 0:
        row.observed = {"error": "unshare -m refused (needs root)"}
        return row
    return None


def output_read_only(out: Path) -> Row:
    row = Row("output directory unwritable (read-only mount)", "clear error before the run starts")
    if _unavailable(row):
        return row
    done = _run_on_tmpfs(out / "ro", "ro,size=64k", steps=20)
    message = [line for line in done.stderr.splitlines() if line.startswith("tractor-sil run:")]
    row.observed = {"exit_code": done.returncode, "message": message[:1]}
    row.passed = done.returncode == 2 and any("not writable" in m for m in message)
    return row


def output_disk_too_small(out: Path, steps: int = 200) -> Row:
    row = Row(
        f"disk too small for the run (tmpfs of {TINY_TMPFS})",
        "clear error before the run starts (exit 2, free space named)",
    )
    if _unavailable(row):
        return row
    done = _run_on_tmpfs(out / "small", f"size={TINY_TMPFS}", steps=steps)
    message = [line for line in done.stderr.splitlines() if line.startswith("tractor-sil run:")]
    row.observed = {"exit_code": done.returncode, "message": message[:1]}
    row.passed = done.returncode == 2 and any("MB free" in m for m in message)
    return row


def output_disk_full(out: Path, steps: int = 200) -> Row:
    row = Row(
        f"disk full during the run (tmpfs of {ROOMY_TMPFS}, filled once the run is under way)",
        "the loop stops at once, a clear error (exit 2 naming ENOSPC), what was written is kept, "
        "no recorder crash",
    )
    if _unavailable(row):
        return row
    done = _run_on_tmpfs(out / "full", f"size={ROOMY_TMPFS}", steps=steps, fill=True)
    message = [line for line in done.stderr.splitlines() if line.startswith("tractor-sil run:")]
    kept = [line.split()[-1] for line in done.stdout.splitlines() if line.startswith("-")]
    row.observed = {
        "exit_code": done.returncode,
        "message": message[:1],
        "files_kept": kept,
        "tracebacks": done.stderr.count("Traceback"),
    }
    row.passed = (
        done.returncode == 2
        and any("No space left on device" in m for m in message)
        and {"can.log", "can.blf", "run.mcap"} <= set(kept)
        and row.observed["tracebacks"] == 0
    )
    return row
