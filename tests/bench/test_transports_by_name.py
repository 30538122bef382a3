"""Transports by name (drivers/transports): a new one is one module plus one registry line, and every key a
transport reads is checked with the same one-sentence errors as the rest of a station file.

The throw-away transport below lives in this test module only: it is registered with one line
(``TRANSPORTS["loopback"] = (module, class)``) and a station naming it is checked and recorded
with, no framework file edited.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import procedures
from bench.cli.app import main
from bench.cli.emulate import station_text
from bench.config.station import load_station
from bench.errors import ConfigError
from bench.log.logfile import fast_messages, read_metadata
from bench.log.schema import RUN_METADATA
from bench.run.clock import RealClock
from drivers.i2c import BusWrapper
from drivers.transports import TRANSPORTS, ConfigTable, TransportConfigError
from fixtures import DEFAULT_PROFILE
from fixtures.emulated_bench import build_emulated_bench
from fixtures.profile import load_profile

ROOT = Path(__file__).resolve().parents[2]


# -- the throw-away transport: one module (this one) and one registry line ----------------------------
@dataclass(frozen=True)
class LoopbackSettings:
    max_read_bytes: int
    seed: int
    emulated = False  # to the bench it is hardware like any other: RealBench opens it

    @property
    def where(self) -> str:
        return f"in-process seed {self.seed}"

    def open(self) -> LoopbackBus:
        bench = build_emulated_bench(load_profile(DEFAULT_PROFILE), seed=self.seed, clock=RealClock())
        return LoopbackBus(bench.bus, self.max_read_bytes)


class LoopbackBus(BusWrapper):
    """An emulated unit reached through a transport the framework has never heard of."""

    opened: list[LoopbackBus] = []

    def __init__(self, inner, max_read_bytes: int):
        super().__init__(inner)
        self._max_read_bytes = max_read_bytes
        self.closed = False
        self.largest_read = 0
        LoopbackBus.opened.append(self)

    @classmethod
    def from_config(cls, table: ConfigTable) -> LoopbackSettings:
        limit = table.integer("max_read_bytes", 56, low=14, high=4096)
        if limit % 14:
            raise TransportConfigError(f"key '{table.key('max_read_bytes')}' must be a whole number of IMU FIFO "
                                       f"frames (14 bytes), not {limit}")
        return LoopbackSettings(limit, table.integer("seed", 1, low=0))

    @property
    def max_read_bytes(self) -> int:
        return self._max_read_bytes

    @property
    def link_name(self) -> str:
        return "the loopback link"

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        if read_length > self._max_read_bytes:
            raise ValueError(f"the loopback link moves at most {self._max_read_bytes} bytes, not {read_length}")
        self.largest_read = max(self.largest_read, read_length)
        return self.inner.transfer(address, write, read_length)

    def transfer_without_retry(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        return self.transfer(address, write, read_length)

    def close(self) -> None:
        self.closed = True
        super().close()


@pytest.fixture
def loopback(monkeypatch):
    monkeypatch.setitem(TRANSPORTS, "loopback", (__name__, "LoopbackBus"))  # the one registry line
    LoopbackBus.opened.clear()
    return LoopbackBus.opened


def loopback_station(tmp_path: Path, bus_keys: str = "max_read_bytes = 56\n") -> Path:
    """The default profile's wiring, reached through the loopback transport."""
    path = tmp_path / "loopback.toml"
    path.write_text(station_text(load_profile(DEFAULT_PROFILE), {}) + '\n[bus]\ntransport = "loopback"\n' + bus_keys)
    return path


def test_a_transport_registered_from_a_test_module_is_read_from_its_station_keys(tmp_path, loopback):
    station = load_station(loopback_station(tmp_path, "max_read_bytes = 28\nseed = 4\n"))
    assert station.bus.transport == "loopback" and not station.emulated
    assert station.bus.settings == LoopbackSettings(28, 4) and station.bus.where == "in-process seed 4"
    assert loopback == []  # read, not opened: nothing is opened before a command needs the bus


def test_bench_check_probes_every_device_through_the_new_transport(tmp_path, loopback, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # the table's rows unwrapped
    assert main(["check", "--station", str(loopback_station(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "10 of 10 answered as expected" in out and "loopback in-process seed 1" in out
    (bus,) = loopback
    assert bus.closed


def test_a_recording_runs_through_the_new_transport_and_its_limits(tmp_path, loopback, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    station = loopback_station(tmp_path)
    code = main(["record", "--duration", "1", "--station", str(station), "--serial", "LOOP-1", "--quiet"])
    (bus,) = loopback
    assert bus.closed and 14 <= bus.largest_read <= 56  # the FIFO was drained in reads the transport can carry
    (run_dir,) = list((tmp_path / "runs").iterdir())
    result = json.loads((run_dir / "result.json").read_text())
    # a wall-clock capture on a loaded host may drop a sample (a FAIL of the acquisition), never an ERROR
    assert (code, result["outcome"]) in ((0, "PASS"), (1, "FAIL"))
    assert "record.imu_dropped_samples" in {m["name"] for m in result["measurements"]}
    run = read_metadata(run_dir / "run.mcap")[RUN_METADATA]
    assert run["transport"] == "loopback" and run["max_read_bytes"] == "56" and run["emulated"] == "false"
    assert run["serial"] == "LOOP-1"
    reads = [json.loads(data)["read_length"] for _, _, data in fast_messages(run_dir / "run.mcap",
                                                                             {"/bus/transaction"})]
    assert reads and max(reads) == bus.largest_read


def test_the_new_transport_is_listed_with_the_known_ones_and_its_own_checks_name_the_key(tmp_path, loopback):
    path = tmp_path / "s.toml"
    path.write_text('[station]\nname = "s"\n[bus]\ntransport = "usb"\n')
    with pytest.raises(ConfigError, match="must be one of emulated, linux-i2c, buspirate, can, loopback, not 'usb'"):
        load_station(path)
    with pytest.raises(ConfigError) as info:
        load_station(loopback_station(tmp_path, "max_read_bytes = 30\n"))
    assert str(info.value) == (f"{tmp_path / 'loopback.toml'}: key 'bus.max_read_bytes' must be a whole number of "
                               "IMU FIFO frames (14 bytes), not 30")
    with pytest.raises(ConfigError, match="unknown key 'bus.port'"):
        load_station(loopback_station(tmp_path, 'port = "/dev/ttyUSB0"\n'))


# -- every transport's keys: the same one-sentence errors as before ---------------------------------
def bus(text: str) -> str:
    return '[station]\nname = "s"\n[bus]\n' + text


@pytest.mark.parametrize("text, sentence", [
    (bus('transport = "usb"\n'), "key 'bus.transport' must be one of emulated, linux-i2c, buspirate, can, not 'usb'"),
    (bus("transport = 3\n"), "key 'bus.transport' must be a string, not 3"),
    (bus('port = "/dev/i2c-1"\n'), "key 'bus.transport' is required but missing"),
    (bus('transport = "emulated"\nprofile = 3\n'), "key 'bus.profile' must be a string, not 3"),
    (bus('transport = "emulated"\nport = "/dev/i2c-1"\n'), "unknown key 'bus.port'"),
    (bus('transport = "linux-i2c"\n'), "key 'bus.port' is required but missing"),
    (bus('transport = "linux-i2c"\nport = "/dev/i2c-1"\nspeed_khz = 400\n'), "unknown key 'bus.speed_khz'"),
    (bus('transport = "buspirate"\nport = "/dev/ttyUSB0"\nspeed_khz = 300\n'),
     "key 'bus.speed_khz' must be 5, 50, 100 or 400, not 300"),
    (bus('transport = "buspirate"\nport = "/dev/ttyUSB0"\nspeed_khz = "fast"\n'),
     "key 'bus.speed_khz' must be a whole number, not 'fast'"),
    (bus('transport = "buspirate"\nport = "/dev/ttyUSB0"\npower = "yes"\n'),
     "key 'bus.power' must be true or false, not 'yes'"),
    (bus('transport = "buspirate"\nport = "/dev/ttyUSB0"\nchannel = "can0"\n'), "unknown key 'bus.channel'"),
    (bus('transport = "can"\nchannel = "can0"\n'), "key 'bus.interface' is required but missing"),
    (bus('transport = "can"\ninterface = "socketcan"\n'), "key 'bus.channel' is required but missing"),
    (bus('transport = "can"\ninterface = "socketcan"\nchannel = "can0"\nbitrate = 5\n'),
     "key 'bus.bitrate' must be within 10000..1000000, not 5"),
    (bus('transport = "can"\ninterface = "socketcan"\nchannel = "can0"\nnode_id = 0\n'),
     "key 'bus.node_id' must be within 1..127, not 0"),
    (bus('transport = "can"\ninterface = "socketcan"\nchannel = "can0"\n[bus.options]\nbitrate = 250000\n'),
     "key 'bus.options.bitrate' repeats 'bus.bitrate': set it once, in [bus]"),
    (bus('transport = "can"\ninterface = "socketcan"\nchannel = "can0"\n[bus.options]\nfd = [1]\n'),
     "key 'bus.options.fd' must be a string, number or true/false, not [1]"),
    (bus('transport = "can"\ninterface = "socketcan"\nchannel = "can0"\noptions = 3\n'),
     "key 'bus.options' must be a table, not int"),
])
def test_each_transport_checks_its_keys_in_one_sentence_naming_the_file(tmp_path, text, sentence):
    path = tmp_path / "station.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_station(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and sentence in message and "\n" not in message


@pytest.mark.parametrize("name, settings", [
    ("emulated.toml", {"profile": "default.toml"}),
    ("linux_i2c.toml", {"port": "/dev/i2c-1"}),
    ("buspirate.toml", {"port": "/dev/ttyUSB0", "speed_khz": 400, "pullups": True, "power": True}),
    ("can_socketcan.toml", {"interface": "socketcan", "channel": "can0", "bitrate": 500000, "node_id": 16,
                            "options": {}}),
    ("can_slcan.toml", {"interface": "slcan", "channel": "/dev/ttyACM0", "bitrate": 500000, "node_id": 16,
                        "options": {"sleep_after_open": 2.0}}),
])
def test_the_example_stations_read_into_their_transports_settings(name, settings):
    station = load_station(ROOT / "fixtures" / "stations" / name, sections=procedures.station_sections())
    assert {k: getattr(station.bus.settings, k) for k in settings} == settings
    assert station.bus.where == next(iter(v for k, v in settings.items() if k in ("profile", "port", "channel")))


def test_a_transport_whose_package_is_missing_is_one_sentence(tmp_path, monkeypatch):
    monkeypatch.setitem(TRANSPORTS, "ft232h", ("drivers.transports.no_such_ft232h_module", "FT232HBus"))
    path = tmp_path / "station.toml"
    path.write_text(bus('transport = "ft232h"\n'))
    with pytest.raises(ConfigError) as info:
        load_station(path)
    assert str(info.value).startswith(f"{path}: the 'ft232h' transport needs a package that is not installed here")


def test_opening_the_emulated_transport_as_hardware_names_the_station(tmp_path):
    from bench.run.real_bench import open_transport

    station = load_station(ROOT / "fixtures" / "stations" / "emulated.toml")
    with pytest.raises(ConfigError, match=r"emulated\.toml: transport 'emulated' is not a real transport"):
        open_transport(station)


# -- the layering: drivers never import bench; commands that open no bus import no transport package ----
def test_the_transports_import_nothing_of_the_bench():
    code = ("import sys, drivers.transports.buspirate, drivers.transports.can_bridge, drivers.transports.linux_i2c, "
            "drivers.transports.emulated; print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('bench', 'fixtures', 'procedures')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    assert out.strip() == "[]"


def test_log_commands_import_no_transport_package(tmp_path):
    log = ROOT / "tests" / "data" / "logs" / "sun_vector_buspirate_pty.mcap"
    code = ("import sys; from bench.cli.app import main; codes = [main(['log', 'info', sys.argv[1]]), "
            "main(['log', 'verify', sys.argv[1]])]; print(codes, sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('serial', 'can', 'smbus2') or m.startswith('drivers.transports.')))")
    out = subprocess.run([sys.executable, "-c", code, str(log)], capture_output=True, text=True, cwd=ROOT,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[0, 0] []"
