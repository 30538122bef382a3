"""Record the emulated logs of this folder again (after a deliberate change of the drivers' transactions).

    python tests/data/logs/record_emulated_logs.py [six_position_emulated attitude_check_emulated ...]

Each is written as ``<name>_batched.mcap``, in today's log format (since adcs-bench 0.3.0: the IMU's samples one
/imu/samples message per FIFO drain; a data-section CRC and self-checking metadata since 0.2.0). The logs of the
earlier versions are kept as they are, never recorded again: they are the proof that earlier logs stay readable
and replayable. ``_crc`` logs were recorded by adcs-bench 0.2.0 (one /imu/sample message per sample), logs
without a suffix by 0.1.0 (before the data-section CRC).

The logs recorded over pseudo-terminals or python-can's virtual bus are made as the README beside this
script says; this script makes the ones recorded on the in-process emulated bench.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

import procedures  # noqa: E402
from bench.run.runner import execute  # noqa: E402
from bench.run.session import emulated_setup  # noqa: E402
from fixtures import DEFAULT_PROFILE, PROFILES_DIR  # noqa: E402
from fixtures.attitude_fixture import default_poses  # noqa: E402
from fixtures.jig import OperatorScript  # noqa: E402
from fixtures.profile import load_profile  # noqa: E402
from procedures.attitude_check.descriptor import AttitudeCheckOptions  # noqa: E402
from procedures.attitude_check.station import AttitudeCheckSetup  # noqa: E402
from procedures.imu_calibration.descriptor import ImuCalibrationOptions  # noqa: E402
from procedures.record.descriptor import RecordOptions  # noqa: E402
from procedures.six_position.descriptor import SixPositionOptions  # noqa: E402

HERE = Path(__file__).resolve().parent


def six_position(out: Path) -> Path:
    script = OperatorScript(wrong_face_first={"-Z up"}, bump_during_capture={"+X up"})
    setup, bench = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), out, seed=11,
                                  script=script,
                                  options=SixPositionOptions(capture_seconds=0.2))
    bench.jig.turn_duration_s = 0.3
    return execute(setup).run_dir / "run.mcap"


def sun_vector(out: Path) -> Path:
    profile = load_profile(DEFAULT_PROFILE)
    lamps = tuple(profile.light_panel.lamps[i] for i in (0, 4, 8, 12))
    profile = replace(profile, light_panel=replace(profile.light_panel, lamps=lamps))
    setup, _ = emulated_setup(procedures.get("sun-vector"), profile, out, seed=11)
    return execute(setup).run_dir / "run.mcap"


def attitude_check(out: Path) -> Path:
    profile = load_profile(DEFAULT_PROFILE)
    calibration = out / "magnetometer.json"
    out.mkdir(parents=True, exist_ok=True)
    calibration.write_text(json.dumps({"magnetometer": {"hard_iron_uT": profile.magnetometer.hard_iron_uT.tolist(),
                                                        "soft_iron": profile.magnetometer.soft_iron.tolist()}}))
    poses = tuple(p for p in default_poses(np.eye(3)) if p.name in ("reference", "turn-z-45"))
    setup, _ = emulated_setup(procedures.get("attitude-check"), profile, out, seed=11,
                              options=AttitudeCheckOptions(calibration=(calibration,)),
                              station_settings={"attitude_check": AttitudeCheckSetup(lamp=4, poses=poses)})
    return execute(setup).run_dir / "run.mcap"


def self_test(out: Path) -> Path:
    setup, _ = emulated_setup(procedures.get("self-test"), load_profile(DEFAULT_PROFILE), out, seed=11)
    return execute(setup).run_dir / "run.mcap"


def mag_calibration(out: Path) -> Path:
    setup, _ = emulated_setup(procedures.get("mag-calibration"), load_profile(PROFILES_DIR / "strong_soft_iron.toml"),
                              out, seed=11)
    return execute(setup).run_dir / "run.mcap"


def imu_calibration(out: Path) -> Path:
    """The shortest run the procedure takes (12 orientations held 2 s) on the unit with gyro errors: a small log."""
    setup, _ = emulated_setup(procedures.get("imu-calibration"), load_profile(PROFILES_DIR / "imu_errors.toml"),
                              out, seed=11, options=ImuCalibrationOptions(orientations=12, hold_s=2.0))
    return execute(setup).run_dir / "run.mcap"


def record(out: Path) -> Path:
    """One second of ``bench record --emulate`` (IMU at 1 kHz, magnetometer, six faces), seed 11."""
    setup, _ = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), out, seed=11,
                              options=RecordOptions(duration_s=1.0))
    return execute(setup).run_dir / "run.mcap"


RECORDINGS = {"six_position_emulated": six_position, "record_emulated": record, "sun_vector_emulated": sun_vector,
              "attitude_check_emulated": attitude_check, "self_test_emulated": self_test,
              "mag_calibration_emulated": mag_calibration, "imu_calibration_emulated": imu_calibration}


def main() -> None:
    names = sys.argv[1:] or list(RECORDINGS)
    for name in names:
        if name not in RECORDINGS:
            raise SystemExit(f"unknown log {name!r}: choose from {', '.join(RECORDINGS)}")
        with tempfile.TemporaryDirectory() as tmp:
            log = RECORDINGS[name](Path(tmp))
            target = HERE / f"{name}_batched.mcap"
            shutil.copy(log, target)
        print(f"recorded {target.name} ({target.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
