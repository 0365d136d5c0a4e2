"""Fault injection into a running SIL loop (`tractor-sil faults`): a fault-injecting CAN bus, a
failing NMPC solver, taps that attribute what the ECU did to each injected frame, and the rows of
the fault matrix, each run against the real FMU, Zenoh sessions and python-can bus."""
