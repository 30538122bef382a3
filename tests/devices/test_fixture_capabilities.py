"""Every fixture a procedure can be handed (real, emulated, rebuilt from a log) is the capability it uses."""

from __future__ import annotations

import numpy as np
import pytest

import procedures
from bench.devices.fixture_capabilities import Jig, LightPanel, PanelController, PosingPanel
from bench.log.replay import replay_setup
from fixtures import DEFAULT_PROFILE
from fixtures.attitude_fixture import AttitudeFixture, default_poses
from fixtures.emulated_bench import build_emulated_bench
from fixtures.jig import ManualJig
from fixtures.light_panel import LightPanel as RealLightPanel
from fixtures.light_panel import LightPanelController, PanelLamp
from fixtures.profile import load_profile
from tests.conftest import DATA

KIND = {"six-position": Jig, "record": Jig, "sun-vector": LightPanel, "attitude-check": PosingPanel}


def _real_panel() -> RealLightPanel:
    controller = LightPanelController(port=None)  # never spoken to here: only its shape is looked at
    return RealLightPanel(controller, [PanelLamp(0, np.array([0.0, 0.0, 1.0]))], np.eye(3), clock=None)


def test_the_real_fixtures_are_their_capabilities():
    panel = _real_panel()
    assert isinstance(ManualJig(), Jig)
    assert isinstance(panel, LightPanel) and isinstance(panel.controller, PanelController)
    assert isinstance(AttitudeFixture(panel), PosingPanel)


def test_the_emulated_fixtures_are_their_capabilities():
    bench = build_emulated_bench(load_profile(DEFAULT_PROFILE), seed=1)
    assert isinstance(bench.jig, Jig)
    assert isinstance(bench.panel, LightPanel) and isinstance(bench.panel.controller, PanelController)
    assert isinstance(bench.attitude_fixture(default_poses(bench.panel.body_from_fixture)), PosingPanel)


def test_a_jig_is_not_taken_for_a_light_panel():
    assert not isinstance(ManualJig(), LightPanel)
    assert not isinstance(_real_panel(), Jig)


@pytest.mark.parametrize("name, log", [("six-position", "six_position_emulated_crc.mcap"),
                                       ("sun-vector", "sun_vector_buspirate_pty.mcap"),
                                       ("attitude-check", "attitude_check_emulated_crc.mcap")])
def test_the_fixture_a_replay_rebuilds_is_the_capability_of_its_procedure(tmp_path, name, log):
    setup, _ = replay_setup(DATA / "logs" / log, procedures.get(name), tmp_path)
    assert isinstance(setup.fixture, KIND[name])
