"""The emulated serial devices cut their byte stream into command lines the way a serial link delivers it."""

from drivers.emulated.lines import LineSplitter


def test_a_command_split_over_several_reads_comes_out_once_whole():
    lines = LineSplitter(b"\r")
    assert list(lines.lines(b"t0108")) == []
    assert list(lines.lines(b"1122\rO")) == ["t01081122"]
    assert list(lines.lines(b"\r")) == ["O"]


def test_several_commands_in_one_read_come_out_in_order_and_garbage_bytes_are_replaced():
    lines = LineSplitter(b"\n")
    assert list(lines.lines(b"*IDN?\nLAMP 2\n\xffX\npartial")) == ["*IDN?", "LAMP 2", "\ufffdX"]
    assert list(lines.lines(b"\n")) == ["partial"]
