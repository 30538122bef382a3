"""The thermal procedure as the framework sees it: its options and its entries.

``--setpoints`` is the way up; the way back down (the same set points but the highest, in reverse) is added,
so that every run measures the hysteresis. Without it the station's ``[thermal] setpoints_c`` is used, else
−20 to +60 °C in 10 °C steps. ``--six-position`` (or a station whose ``[jig] automated`` is true) takes the
six-position calibration at every set point with the automated jig.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.run.descriptor import StationSection, in_folder, lazy, option

DEFAULT_SETPOINTS_C = (-20.0, -10.0, 0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0)


@dataclass(frozen=True)
class ThermalOptions:
    setpoints: str = option("", "--setpoints", "the chamber's set points on the way up, °C, comma-separated "
                            "(the way back down is added); default the station's [thermal] setpoints_c, else "
                            "-20 to 60 in 10 °C steps", metavar="C,C,...", parse=str)
    calibration: tuple[Path, ...] = option((), "--calibration", "a calibration.json whose sections this run's "
                                           "calibration.json carries unchanged beside its \"temperature\" section",
                                           parse=Path, metavar="FILE")
    six_position: bool = option(False, "--six-position", "at every set point, after the soak, have the automated "
                                "jig turn the unit through the six positions of seed Table 1 and take the "
                                "accelerometer's offsets (and sensitivities) from their calibration rather than "
                                "from one fixed pose; the default when the station's [jig] automated is true "
                                "(with --emulate: the emulated automated jig)")
    resume: str = option("", "--resume", "the log of an interrupted thermal run: continue it from its last "
                         "completed set point (its plan and captures are read back from the log)", metavar="LOG",
                         parse=str)


DESCRIPTOR = in_folder(
    __package__, ("build", "check", "rebuild", "log_specs", "reanalyse", "report_section"),
    name="thermal",
    summary="Temperature dependence of the MPU-9250 and AK8963: gyro bias polynomial, accel and mag offset tempcos",
    options=ThermalOptions,
    key_results=("gyro.bias_c1.x", "gyro.bias_c1.y", "gyro.bias_c1.z", "accel.offset_tempco.x",
                 "accel.offset_tempco.y", "accel.offset_tempco.z", "mag.offset_tempco.x", "mag.offset_tempco.y",
                 "mag.offset_tempco.z"),
    station_section=StationSection("thermal", lazy("procedures.thermal.build:read_station_section")),
)
