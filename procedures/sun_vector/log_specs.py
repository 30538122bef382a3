"""What a sun-vector log holds for its replay, re-analysis and report: the result's data, the light panel's
identity and the responsivities used (the attitude check, which runs the same light steps, shares them); the
topics it writes, and the Foxglove arrows of each lamp's true and estimated sun direction in the unit's frame."""

from __future__ import annotations

from bench.log import foxglove
from bench.log.schema import FIXTURE_STATE, LIGHT_READING, SUN_ESTIMATE
from bench.log.specs import (
    BOOL,
    MAX_FACES,
    MAX_LAMPS,
    NAME,
    ROTATION,
    UNIT_VECTOR,
    ProcedureSpecs,
    integer,
    listing,
    mapping,
    number,
    obj,
    result_number,
    text,
    vector,
)
from drivers.tcs34725_registers import GAINS

POSITION_M = vector(3, number(-1.0, 1.0))  # m: a face on the unit, the unit on the fixture
ANGULAR_RESPONSE = listing(vector(2, number(0.0, 90.0)), 1000, 2)  # [[angle_deg, relative], …]
RESULT_FACE = obj({"face": NAME, "normal_body": UNIT_VECTOR, "mux_channel": integer(0, 7), "identified": BOOL,
                   "problem": text(), "responsivity_used": result_number(), "dark_counts": result_number(),
                   "position_body_m": POSITION_M, "angular_response": ANGULAR_RESPONSE},
                  ["face", "normal_body", "identified", "problem", "responsivity_used", "dark_counts"])
LIGHT_SETTINGS = {"dark_readings": integer(1, 10_000), "threshold_sigma": number(1e-6, 1e6),
                  "readings_per_lamp": integer(1, 10_000)}

RESULT_DATA = obj({
    "faces": listing(RESULT_FACE, MAX_FACES, 1),
    "lamps": listing(obj({"index": integer(0, MAX_LAMPS - 1), "truth_body": UNIT_VECTOR,
                          "distance_m": number(0.0, 1e7),
                          "estimate_body": vector(3, null=True), "error_deg": result_number(0, 360),
                          "faces_used": listing(NAME, MAX_FACES), "reason": text(),
                          "faces": mapping(obj({"clear": number(0, 65535), "atime": integer(0, 255),
                                                "gain": {"type": "integer", "enum": list(GAINS)},
                                                "saturated": BOOL}, ["clear", "atime", "gain", "saturated"]))},
                         ["index", "truth_body", "estimate_body", "error_deg", "faces_used", "faces"]),
                     MAX_LAMPS),
    "settings": obj(LIGHT_SETTINGS, ["dark_readings", "threshold_sigma"]),
    "face_calibration": mapping(obj({"responsivity": number(0, 1e6), "dark_offset_counts": number(),
                                     "angular_exponent": number(-5, 5)},
                                    ["responsivity", "dark_offset_counts"])),
    "rms_error_deg": result_number(0, 360), "max_error_deg": result_number(0, 360)},
    ["faces", "lamps"])

# The events a light run's replay and re-analysis build from.
LIGHT_EVENTS = {
    "panel_identified": obj({"idn": text(1000), "lamps": integer(1, MAX_LAMPS), "body_from_fixture": ROTATION,
                             "lamp_directions_fixture": listing(UNIT_VECTOR, MAX_LAMPS, 1),
                             "lamp_distances_m": listing(number(0.0, 1e7, null=True), MAX_LAMPS),
                             "unit_offset_fixture_m": POSITION_M},
                            ["idn", "lamps", "body_from_fixture", "lamp_directions_fixture"]),
    "responsivity": obj({"responsivities": mapping(number(1e-9, 1e6)), "source": text(1000),
                         "angular_exponents": mapping(number(-5, 5))}, ["responsivities"]),
}

TRUTH_COLOR = (1.0, 0.8, 0.0, 1.0)  # the lamp's direction: yellow
ESTIMATE_COLOR = (0.2, 0.5, 1.0, 1.0)  # the estimated sun vector: blue, a little shorter so both show
SUN_ARROWS = foxglove.arrows(SUN_ESTIMATE.name, "/foxglove/sun_vectors", frame="unit", entity="sun",
                             drawn=(foxglove.Arrow("truth_body", TRUTH_COLOR, 1.0),
                                    foxglove.Arrow("estimate_body", ESTIMATE_COLOR, 0.9)))

SPECS = ProcedureSpecs(result_data=RESULT_DATA, result_main="lamps", events=LIGHT_EVENTS,
                       topics=(FIXTURE_STATE, LIGHT_READING, SUN_ESTIMATE), foxglove=(SUN_ARROWS,))


def log_specs() -> ProcedureSpecs:
    return SPECS
