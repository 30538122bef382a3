"""Light-panel sun-vector test with TCS34725 sensors on the faces of the unit.

Under a light panel whose lamps stand at known directions, the bench reads
every face in the dark, then under each lamp alone, and estimates the sun
vector in the body frame from the dark-subtracted, responsivity-corrected
clear counts (``bench.analysis.sun_vector``). Each estimate is judged by its
angle to the truth, the lamp's direction rotated into the body frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from bench.analysis import sun_vector as sv
from bench.config.wiring import FaceWiring
from bench.devices.assembly import FacesPlan, open_faces
from bench.devices.capabilities import LightSensor
from bench.errors import HardwareError
from bench.log.schema import LIGHT_READING, SUN_ESTIMATE
from bench.run.advice import Advice, RunPlace
from bench.run.answers import enter_only
from bench.run.context import RunContext
from bench.run.operator import Prompt
from bench.run.procedure import Step
from bench.run.records import MeasurementSpec
from drivers import tcs34725_registers as tcs_regs
from drivers.tcs34725 import RANGE_LADDER, RgbcReading, dn40, measure_auto_many, measure_together
from fixtures.light_panel import PanelLamp
from procedures.repeat_readings import log_panel_link_faults, repeatable
from procedures.sun_vector.advice import sun_vector_advice
from procedures.sun_vector.analysis import (
    REFERENCE_SETTING,
    DarkFrame,
    FaceReadings,
    dark_frame,
    face_geometry,
    face_values,
    lamp_error_deg,
    lamp_estimate,
    set_values,
)
from procedures.sun_vector.geometry import distance_entry, face_geometry_entry, panel_geometry_fields


def _setting_text(setting: tuple[int, int]) -> str:
    atime, gain = setting
    return f"{tcs_regs.integration_ms(atime):.0f} ms ×{gain}"


class TimedReading(NamedTuple):
    """A reading and the clock time it was taken (a repeatable reading's attributes pass through)."""

    time: float
    reading: RgbcReading

    def __getattr__(self, name):
        return getattr(self.reading, name)


@dataclass
class Settings:
    dark_readings: int = 8  # per face and per gain/integration setting
    readings_per_lamp: int = 3  # averaged, per face and lamp
    threshold_sigma: float = 5.0  # a face is lit when its signal exceeds this many standard deviations


@dataclass
class FaceState:
    spec: FaceWiring
    sensor: LightSensor | None = None
    identity: str = ""
    problem: str = ""
    responsivity: float = 1.0
    angular_exponent: float = 0.0  # the shape a face calibration fitted on the stated angular response
    dark_mean: dict[int, float] = field(default_factory=dict)  # ladder index -> mean clear counts
    dark_sigma: dict[int, float] = field(default_factory=dict)  # ladder index -> std of one reading
    setting: int = REFERENCE_SETTING  # where auto-ranging starts next time


class SunVectorTest:
    name = "sun-vector"
    title = "Light-panel sun-vector test"

    def __init__(self, faces: list[FaceWiring], lamps: list[PanelLamp], mux_address: int = 0x70,
                 responsivities: dict[str, float] | None = None, calibrate_faces: bool = False,
                 settings: Settings | None = None, angular_exponents: dict[str, float] | None = None):
        self.faces = [FaceState(f, responsivity=(responsivities or {}).get(f.name, 1.0),
                                angular_exponent=(angular_exponents or {}).get(f.name, 0.0)) for f in faces]
        self.angular_exponents = angular_exponents
        self.lamps = lamps
        self.mux_address = mux_address
        self.calibrate_faces = calibrate_faces
        self.responsivity_source = "calibration file" if responsivities else "nominal"
        self.settings = settings or Settings()
        self.lamp_results: list[dict] = []
        self.signals = np.full((len(faces), len(lamps)), np.nan)  # nominal-responsivity signals, for the fit
        self.saturated_readings = 0
        self.dark = DarkFrame()
        self.setup_text = ("Mount the unit on the light-panel fixture in its reference orientation (body axes as the "
                           "station's body_from_fixture describes), close the panel's cover so no room light reaches "
                           "the faces, and press Enter.")

    def steps(self) -> list[Step]:
        return [
            Step("identify", "Identify the face sensors and the light panel", self.identify,
                 (MeasurementSpec("light.sensors_unidentified", "count",
                                  "configured face sensors that did not answer as a TCS3472x"),)),
            Step("dark", "Dark frame: every lamp off", self.dark_frame,
                 tuple(MeasurementSpec(f"light.dark_counts.{f.spec.name}", "counts",
                                       f"clear counts of face {f.spec.name} in the dark frame at 154 ms, gain 1")
                       for f in self.faces)),
            Step("lamps", "Each lamp alone: read the faces, estimate the sun vector", self.lamp_sequence,
                 tuple(MeasurementSpec(f"light.lamp_error_deg.{lamp.index}", "deg",
                                       f"angle between the estimated and true sun vector under lamp {lamp.index}")
                       for lamp in self.lamps)),
            Step("judge", "Judge the whole set of lamps", self.judge,
                 (MeasurementSpec("light.rms_error_deg", "deg", "RMS sun-vector error over the determined lamps"),
                  MeasurementSpec("light.lamps_undetermined", "count",
                                  "lamps that left too few usable faces to fix a direction"),
                  MeasurementSpec("light.saturated_readings", "count",
                                  "face readings saturated even at the least sensitive setting"))),
        ]

    def geometry(self, calibrated: bool = True):
        """The faces as the bench knows them (positions, stated responses; with ``calibrated`` the shapes a
        face calibration fitted too): what the estimator and the face calibration model."""
        return face_geometry([f.spec.normal_body for f in self.faces], [f.spec.position_body_m for f in self.faces],
                             [f.spec.angular_response for f in self.faces],
                             [f.angular_exponent if calibrated else 0.0 for f in self.faces])

    @property
    def _usable(self) -> list[FaceState]:
        return [f for f in self.faces if f.sensor is not None]

    # -- step 1 --------------------------------------------------------------------
    def identify(self, ctx: RunContext) -> None:
        panel = ctx.fixture
        ctx.ask(Prompt("setup", self.setup_text, context={"fixture": panel.name},
                       answers=enter_only("when the unit is mounted and the cover closed"),
                       reask="Press Enter when the unit is mounted and the cover closed"))
        log_panel_link_faults(ctx, panel.controller)
        idn = panel.controller.identify()
        count = panel.controller.lamp_count()
        if count != len(self.lamps):
            raise HardwareError(f"the light panel reports {count} lamps but the configuration lists "
                                f"{len(self.lamps)}: check the lamp table against the panel")
        ctx.event("panel_identified", f"Light panel: {idn}, {count} lamps.", idn=idn, lamps=count,
                  body_from_fixture=np.asarray(panel.body_from_fixture).tolist(),
                  lamp_directions_fixture=[np.asarray(lamp.direction_fixture).tolist() for lamp in self.lamps],
                  **panel_geometry_fields(panel, self.lamps))
        opened = open_faces(ctx, self.mux_address, [f.spec for f in self.faces], FacesPlan())
        for face, up in zip(self.faces, opened, strict=True):
            face.sensor, face.problem = up.sensor, up.problem
            face.identity = up.identity.part if up.identity else ""
        identified = face_values([f.spec.name for f in self.faces], [f.sensor is not None for f in self.faces],
                                 DarkFrame())
        ctx.measure("light.sensors_unidentified", identified["light.sensors_unidentified"])
        shapes = {"angular_exponents": {f.spec.name: f.angular_exponent for f in self.faces}} \
            if self.angular_exponents else {}
        ctx.event("responsivity", f"Face responsivities: {self.responsivity_source}.", show=False,
                  responsivities={f.spec.name: f.responsivity for f in self.faces}, source=self.responsivity_source,
                  **shapes)

    # -- step 2 --------------------------------------------------------------------
    def _log_reading(self, ctx: RunContext, face: FaceState, reading: RgbcReading, phase: str,
                     lamp: int | None, at: float | None = None) -> None:
        """Log one reading, at ``at`` (when it was taken) or now."""
        t = ctx.clock.now() if at is None else at
        light = dn40(reading.clear, reading.red, reading.green, reading.blue, reading.atime, reading.gain)
        ctx.log.write(LIGHT_READING, {"time": t, "face": face.spec.name,
                                      "mux_channel": face.spec.mux_channel, "phase": phase, "lamp": lamp,
                                      **reading.as_dict(), "lux": light.lux, "cct_k": light.cct_k}, at=t)

    def dark_frame(self, ctx: RunContext) -> None:
        panel = ctx.fixture
        panel.switch(None)
        ctx.fixture_state("all off", 1, self._lit_state(panel))
        faces = self._usable
        clears: dict[tuple[str, int, int], list[int]] = {}
        for number, setting in enumerate(RANGE_LADDER, start=1):  # every face integrates at once
            ctx.operator.status(f"Dark frame: every lamp off, setting {number} of {len(RANGE_LADDER)} "
                                f"({_setting_text(setting)})…")
            taken = self._dark_set(ctx, setting, self.settings.dark_readings)
            sets = repeatable(ctx, [f.spec.name for f in faces], taken,
                              lambda k, setting=setting: self._dark_set(ctx, setting, k),
                              [None] * len(faces), f"in the dark frame at {_setting_text(setting)}")
            for face, bucket in zip(faces, sets, strict=True):
                for t, reading in bucket:
                    self._log_reading(ctx, face, reading, "dark", None, at=t)
                clears[(face.spec.name, *setting)] = [r.clear for _, r in bucket]
        self.dark = dark_frame(clears, [f.spec.name for f in faces])
        for face in faces:
            for index, setting in enumerate(RANGE_LADDER):
                face.dark_mean[index] = self.dark.mean[(face.spec.name, *setting)]
                face.dark_sigma[index] = self.dark.sigma[(face.spec.name, *setting)]
        values = face_values([f.spec.name for f in self.faces], [f.sensor is not None for f in self.faces],
                             self.dark)
        for face in self.faces:
            ctx.measure(f"light.dark_counts.{face.spec.name}", values[f"light.dark_counts.{face.spec.name}"])

    def _dark_set(self, ctx: RunContext, setting: tuple[int, int], count: int) -> list[list[TimedReading]]:
        """``count`` dark readings of every face at one setting, each with the time it was taken."""
        faces = self._usable
        sets: list[list[TimedReading]] = [[] for _ in faces]
        for _ in range(count):
            for bucket, reading in zip(sets, measure_together([f.sensor for f in faces], [setting] * len(faces)),
                                       strict=True):
                bucket.append(TimedReading(ctx.clock.now(), reading))
        return sets

    @staticmethod
    def _lit_state(panel) -> str:
        lit = panel.controller.lit()
        return "all off" if lit is None else f"lamp {lit}"

    # -- step 3 --------------------------------------------------------------------
    def read_faces(self, ctx: RunContext, lamp: int) -> dict[str, tuple[FaceReadings, dict]]:
        """Per usable face: its readings under the lamp, and their details for the result.

        The faces auto-range and integrate together; each then takes further
        readings at the setting it settled on, and their mean is kept.
        """
        faces = self._usable
        ranged = measure_auto_many([f.sensor for f in faces], [f.setting for f in faces])
        settings = [RANGE_LADDER[index] for _, index in ranged]

        def more(count: int) -> list[list[RgbcReading]]:
            readings: list[list[RgbcReading]] = [[] for _ in faces]
            for _ in range(count):
                for bucket, reading in zip(readings, measure_together([f.sensor for f in faces], settings),
                                           strict=True):
                    bucket.append(reading)
            return readings

        first = [[reading] + extra for (reading, _), extra in
                 zip(ranged, more(self.settings.readings_per_lamp - 1), strict=True)]
        readings = repeatable(ctx, [f.spec.name for f in faces], first, more,
                              [f.dark_sigma[index] for f, (_, index) in zip(faces, ranged, strict=True)],
                              f"under lamp {lamp}")
        out = {}
        for face, (_, index), bucket in zip(faces, ranged, readings, strict=True):
            first = bucket[0]
            face.setting = index
            for r in bucket:
                self._log_reading(ctx, face, r, "lamp", lamp)
            saturated = any(r.saturated for r in bucket)
            clears = tuple(r.clear for r in bucket)
            details = {"clear": float(np.mean(clears)), "dark": face.dark_mean[index], "atime": first.atime,
                       "gain": first.gain, "saturated": saturated}
            out[face.spec.name] = (FaceReadings(clears, first.atime, first.gain, saturated), details)
        return out

    def measure_sun(self, ctx: RunContext, lamp: int) -> tuple[sv.SunEstimate, dict]:
        """Read every face under the lamp that is lit and estimate the sun vector (body frame); returns the
        estimate and the per-face details (signals in normalised clear units, responsivity-corrected)."""
        read = self.read_faces(ctx, lamp)
        result = lamp_estimate([(f.spec.name, f.spec.normal_body) for f in self.faces],
                               {name: readings for name, (readings, _) in read.items()}, self.dark,
                               {f.spec.name: f.responsivity for f in self.faces}, self.settings.dark_readings,
                               self.settings.threshold_sigma, self.geometry(), ctx.fixture.distance_m(lamp))
        self.saturated_readings += result.saturated
        details = {}
        for i, face in enumerate(self.faces):
            if face.spec.name not in read:
                continue
            readings, detail = read[face.spec.name]
            self.signals[i, lamp] = np.nan if readings.saturated else result.nominal[face.spec.name]
            details[face.spec.name] = {**detail, "signal": result.signals[i], "sigma": result.sigmas[i]}
        return result.estimate, details

    def switch_checked(self, ctx: RunContext, lamp: int) -> None:
        """Light one lamp alone and check that the controller says so."""
        panel = ctx.fixture
        panel.switch(lamp)
        state = self._lit_state(panel)
        ctx.fixture_state(f"lamp {lamp}", 1, state)
        if state != f"lamp {lamp}":
            raise HardwareError(f"the light panel reports '{state}' after lamp {lamp} was switched on: "
                                "check the panel controller")

    def lamp_sequence(self, ctx: RunContext) -> None:
        panel = ctx.fixture
        for number, lamp in enumerate(self.lamps, start=1):
            ctx.operator.status(f"Lamp {lamp.index} ({number} of {len(self.lamps)}): reading the faces…")
            self.switch_checked(ctx, lamp.index)
            estimate, details = self.measure_sun(ctx, lamp.index)
            truth = panel.direction_body(lamp.index)
            error = lamp_error_deg(estimate, truth)
            entry = {
                "index": lamp.index, "direction_fixture": lamp.direction_fixture.tolist(),
                "truth_body": truth.tolist(), **distance_entry(panel.distance_m(lamp.index)),
                "estimate_body": estimate.direction_body.tolist() if estimate.determined else None,
                "error_deg": error if estimate.determined else None,
                "faces_used": [self.faces[i].spec.name for i in estimate.lit_faces],
                "dark_pairs": [[self.faces[i].spec.name, self.faces[j].spec.name] for i, j in estimate.dark_pairs],
                "reason": estimate.reason, "faces": details,
            }
            self.lamp_results.append(entry)
            ctx.log.write(SUN_ESTIMATE, {
                "time": ctx.clock.now(), "lamp": lamp.index, "direction_fixture": entry["direction_fixture"],
                "truth_body": entry["truth_body"], "estimate_body": entry["estimate_body"],
                "error_deg": entry["error_deg"], "faces_used": entry["faces_used"], "dark_pairs": entry["dark_pairs"],
                "signals": {k: v["signal"] for k, v in details.items()}, "reason": estimate.reason})
            if estimate.determined:
                ctx.event("estimate", f"Lamp {lamp.index}: error {error:.2f}° from faces "
                          f"{', '.join(entry['faces_used'])}.", lamp=lamp.index, error_deg=error)
            else:
                ctx.event("undetermined", f"Lamp {lamp.index}: direction undetermined ({estimate.reason}).",
                          level="warning", lamp=lamp.index, reason=estimate.reason)
            ctx.measure(f"light.lamp_error_deg.{lamp.index}", error)
        panel.switch(None)
        ctx.fixture_state("all off", 1, self._lit_state(panel))

    def cleanup(self, ctx: RunContext) -> None:
        """Leave the panel dark whatever happened (a lamp left on heats the fixture)."""
        if ctx.fixture.lit is not None:
            ctx.fixture.switch(None)

    # -- step 4 --------------------------------------------------------------------
    def judge(self, ctx: RunContext) -> None:
        errors = [e["error_deg"] for e in self.lamp_results if e["error_deg"] is not None]
        values = set_values([float("nan") if e["error_deg"] is None else e["error_deg"] for e in self.lamp_results],
                            self.saturated_readings)
        for name, value in values.items():
            ctx.measure(name, value)
        rms = values["light.rms_error_deg"]
        data = {
            "lamps": self.lamp_results,
            "faces": self.faces_data(),
            "responsivity_source": self.responsivity_source,
            "settings": {"dark_readings": self.settings.dark_readings,
                         "readings_per_lamp": self.settings.readings_per_lamp,
                         "threshold_sigma": self.settings.threshold_sigma},
            "rms_error_deg": rms if errors else None,
            "max_error_deg": max(errors) if errors else None,
        }
        if self.calibrate_faces:
            data["face_calibration"] = self._calibrate(ctx)
        ctx.record.data.update(data)

    def advice(self, result: dict, place: RunPlace) -> Advice | None:
        """A face calibration's verdict and the next command, or the face calibration for a unit failing nominal."""
        return sun_vector_advice(result, place, self.responsivity_source == "nominal", self.calibrate_faces)

    def faces_data(self) -> list[dict]:
        """Each face as the result's data records it (read back by re-analysis)."""
        return [{"face": f.spec.name, "normal_body": np.asarray(f.spec.normal_body).tolist(),
                 "mux_channel": f.spec.mux_channel, "identified": f.sensor is not None, "part": f.identity,
                 "problem": f.problem, "responsivity_used": f.responsivity,
                 "dark_counts": f.dark_mean.get(REFERENCE_SETTING), **face_geometry_entry(f.spec)}
                for f in self.faces]

    def _calibrate(self, ctx: RunContext) -> dict:
        """Fit each face's responsivity from this run's readings; it goes to calibration.json "faces"."""
        normals = np.array([f.spec.normal_body for f in self.faces])
        directions = np.array([ctx.fixture.direction_body(lamp.index) for lamp in self.lamps])
        distances = np.array([ctx.fixture.distance_m(lamp.index) for lamp in self.lamps])
        fit = sv.fit_face_responsivities(normals, directions, self.signals, geometry=self.geometry(calibrated=False),
                                         distances_m=distances, fit_shape=True)
        faces = {}
        for i, face in enumerate(self.faces):
            if not fit.calibrated[i]:
                ctx.event("face_not_calibrated", f"Face {face.spec.name} was lit by too few lamps to calibrate.",
                          level="warning", face=face.spec.name)
                continue
            ref = RANGE_LADDER[REFERENCE_SETTING]
            faces[face.spec.name] = {
                "responsivity": float(fit.responsivity[i]),
                "dark_offset_counts": float(face.dark_mean[REFERENCE_SETTING]
                                            + fit.offset[i] * tcs_regs.counts_per_lux(*ref)),
                "dark_offset_setting": {"atime": ref[0], "gain": ref[1]},
                "normal_body": np.asarray(face.spec.normal_body).tolist(),
                "angular_exponent": float(fit.exponent[i]),
            }
        ctx.record.calibration = {"faces": faces, "fit_rms_residual": fit.rms_residual,
                                  "model": "signal = responsivity · L_lamp · (rho/r)² · g(θ) · cos(θ)^angular_exponent "
                                           "+ dark, g the stated angular response (cosine unless stated), r and θ "
                                           "from the face's position to the lamp; responsivities relative, mean 1"}
        ctx.event("faces_calibrated", "Face responsivities fitted: " + ", ".join(
            f"{k} {v['responsivity']:.3f}" for k, v in faces.items()), faces=faces)
        return faces
