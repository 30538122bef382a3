import pytest

from bench.run.rundir import make_run_dir, run_folder_name, sanitise


@pytest.mark.parametrize("text, expected", [
    ("EMU-0001", "EMU-0001"), ("../../etc", "etc"), ("/abs/path", "abs_path"), ("..", "unknown"),
    ("", "unknown"), ("a b\tc", "a_b_c"), ("SN\x00x", "SN_x"), ("ÄÖ-1", "1"), (".hidden", "hidden"),
    ("x" * 200, "x" * 48),
])
def test_sanitise_keeps_only_safe_characters(text, expected):
    assert sanitise(text) == expected


def test_folder_name_has_time_procedure_and_serial():
    assert run_folder_name(0.0, "six-position", "A/B") == "19700101T000000Z_six-position_A_B"


def test_two_runs_in_the_same_second_get_two_folders(tmp_path):
    a = make_run_dir(tmp_path, 0.0, "p", "s")
    b = make_run_dir(tmp_path, 0.0, "p", "s")
    assert a != b and a.parent == b.parent == tmp_path


def test_a_link_planted_where_the_run_folder_would_go_is_never_used(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    root = tmp_path / "runs"
    root.mkdir()
    (root / run_folder_name(0.0, "p", "s")).symlink_to(elsewhere, target_is_directory=True)
    made = make_run_dir(root, 0.0, "p", "s")
    assert made == root / (run_folder_name(0.0, "p", "s") + "-2") and not made.is_symlink()
    assert list(elsewhere.iterdir()) == []
