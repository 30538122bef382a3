"""The next command repeats the options the run was given (issue 13): --emulate or --station, --profile,
--serial, --out and --limits as typed, each a shell word (shlex-quoted) that a terminal shows as it is (no
escape sequence reaches it) and that the shell reads back as the value."""

import subprocess

import pytest

from bench.cli.app import main
from bench.run.advice import run_options, shell_word


@pytest.mark.parametrize("value", ["EMU-0001", "SN 1", "it's", "a\x1b[31mred", "tab\there", "bidi\u202eevil",
                                   "c1\x9bcsi", "back\\slash'"])
def test_a_shell_word_is_read_back_by_the_shell_as_the_value(value):
    word = shell_word(value)
    assert word.isprintable()  # nothing for the terminal to act on
    echoed = subprocess.run(["bash", "-c", f"printf %s {word}"], capture_output=True, check=True).stdout
    assert echoed.decode() == value


def test_the_run_options_are_given_again_in_the_order_of_the_command_line():
    assert run_options(emulate=True) == "--emulate"
    assert run_options(station="my station.toml", serial="SN 1") == "--station 'my station.toml' --serial 'SN 1'"
    assert run_options(emulate=True, profile="uneven_faces", serial="\x1b") == \
        "--emulate --profile uneven_faces --serial $'\\x1b'"


def test_an_emulated_station_run_with_a_profile_and_a_serial_names_all_three_in_its_next_command(tmp_path, capsys):
    code = main(["run", "sun-vector", "--station", "emulated", "--profile", "uneven_faces", "--serial", "SN 1",
                 "--auto", "--quiet", "--seed", "3", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 1, out  # FAIL: the uneven faces judged on their nominal responsivities
    assert "Next: bench run sun-vector --station emulated --profile uneven_faces --serial 'SN 1' " \
           f"--out {shell_word(str(tmp_path))} --calibrate-faces\n" in out
    assert f"{shell_word(str(tmp_path))}/<its run>/calibration.json" in out  # where the pasted Next writes it


def test_the_next_command_keeps_the_output_folder_and_the_limits_files(tmp_path):
    """Pasted, the next run lands where the advice's later file says and is judged against the same limits."""
    assert run_options(emulate=True, out="runs2", limits=("lim a.toml", "b.toml")) == \
        "--emulate --out runs2 --limits 'lim a.toml' --limits b.toml"
    assert run_options(emulate=True) == "--emulate"  # the default folder is not repeated
