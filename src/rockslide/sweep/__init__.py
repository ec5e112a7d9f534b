"""Parameter sweeps: frequency x amplitude maps on one or many processes."""

from .executors import DaskExecutor, LocalExecutor, SerialExecutor, make_executor
from .grid import CLASSES, MapResult, SweepSpec, axis, classify, frequency_amplitude_map, frequency_amplitude_maps, key, run_point

__all__ = [
    "CLASSES", "DaskExecutor", "LocalExecutor", "MapResult", "SerialExecutor", "SweepSpec", "axis", "classify",
    "frequency_amplitude_map", "frequency_amplitude_maps", "key", "make_executor", "run_point",
]  # fmt: skip
