"""The tractor's sensors, one per module behind one interface (sil.sensors.base.Sensor); the
suite samples them at their rates and delivers each reading after its latency."""

from sil.sensors.suite import SensorsConfig, SensorSuite

__all__ = ["SensorSuite", "SensorsConfig"]
