"""Orchestration of the SIL loop: FMU plant, virtual tractor ECU, scenarios, runner, outputs, CLI."""
