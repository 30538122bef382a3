"""Untrusted text is shown, never obeyed: by a terminal, an XML or HTML parser, a Markdown renderer or a C compiler."""

import copy
import io
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rich.console import Console
from rich.table import Table

from bench.config.calibration_files import calibration_header
from bench.text_safety import (
    c_comment_text,
    c_string_literal,
    html_safe,
    markdown_inline,
    safe_text,
    terminal_safe,
    xml_safe,
)

HOSTILE = ["X */ int injected_by_serial = 1; /*", "\x1b[2J\x1b]0;pwned\x07EVIL", "A\x01\x02\x7fB",
           'A"; int injected_by_quote = 1; char *s = "', "back\\", "tri??/", "??=define injected_by_trigraph 1",
           "line\nint injected_by_newline = 1;", "\\x41F", "\x41\x46", "nul\x00byte", "ü µ° −1 雪 😀",
           "\udcff undecodable", "\u202eevil\u202c", "\x9b2J", "a\rb", "tab\there"]
ANY_TEXT = st.text(alphabet=st.characters(codec="utf-8") | st.characters(categories=["Cs", "Cc", "Cf"]))
RAW_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069\ud800-\udfff]")


def test_terminal_safe_escapes_escape_sequences_visibly():
    assert terminal_safe("\x1b[2J\x1b]0;pwned\x07EVIL") == "\\x1b[2J\\x1b]0;pwned\\x07EVIL"
    assert terminal_safe("\x9b2J") == "\\x9b2J"  # the 8-bit CSI
    assert terminal_safe("\u202eevil") == "\\u202eevil"  # a bidi override reorders what follows
    assert terminal_safe("\udcff") == "\\udcff"  # an undecodable byte from the command line
    assert terminal_safe("two\nlines") == "two\\x0alines" and terminal_safe("two\nlines", multiline=True) == \
        "two\nlines"


def test_terminal_safe_leaves_ordinary_text_alone():
    text = "accel.zero_g_offset.x −39.977 mg at 24.0 °C, µT, ≤ 5, [bold] 'quoted' \\path"
    assert terminal_safe(text) == text


@given(ANY_TEXT)
@settings(max_examples=300, deadline=None)
def test_no_text_keeps_a_control_character_for_the_terminal(text):
    assert not RAW_CONTROL.search(terminal_safe(text))
    assert not RAW_CONTROL.search(terminal_safe(text, multiline=True).replace("\n", "").replace("\t", ""))


def test_safe_text_is_never_rich_markup_nor_an_emoji_code():
    out = io.StringIO()
    console = Console(file=out, width=200, color_system=None)
    table = Table(title=safe_text("[bold red]title[/]"))
    table.add_column("c")
    table.add_row(safe_text("[link=http://x]click[/link] :pile_of_poo: \x1b[31m"))
    console.print(table)
    shown = out.getvalue()
    assert "[bold red]title[/]" in shown and "[link=http://x]click[/link] :pile_of_poo: \\x1b[31m" in shown
    assert "\x1b" not in shown


@given(ANY_TEXT)
@settings(max_examples=300, deadline=None)
def test_any_text_in_xml_attributes_and_text_parses(text):
    safe = xml_safe(text)
    element = ET.Element("property", {"name": "serial", "value": safe})
    element.text = safe
    parsed = ET.fromstring(ET.tostring(element, encoding="unicode"))
    assert parsed.get("value") == safe
    assert (parsed.text or "") == re.sub("\r\n?", "\n", safe)  # XML reads every line end as \n


def test_xml_safe_keeps_the_serial_readable():
    assert xml_safe("A\x01\x02\x7fB") == "A\\x01\\x02\\x7fB"
    assert xml_safe("tab\tnew\nline") == "tab\tnew\nline" and xml_safe("\ufffe") == "\\ufffe"


def test_html_safe_escapes_markup_quotes_and_controls():
    assert html_safe("<script>alert('x')</script>\x1b") == "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;\\x1b"
    assert html_safe('" onload="evil') == "&quot; onload=&quot;evil"


def _cells(row: str) -> list[str]:
    """The cells of a Markdown table row, split at pipes that are not backslash-escaped."""
    return re.split(r"(?<!\\)\|", row.strip().strip("|"))


@given(st.lists(ANY_TEXT, min_size=1, max_size=4))
@settings(max_examples=200, deadline=None)
def test_no_value_can_add_a_cell_or_a_line_to_a_markdown_table(values):
    row = "| " + " | ".join(markdown_inline(v) for v in values) + " |"
    assert "\n" not in row and "\r" not in row
    assert len(_cells(row)) == len(values)


def test_markdown_inline_escapes_formatting():
    assert markdown_inline("a|b `c` *d* _e_ [f](g) <h> \\ i\nj") == \
        r"a\|b \`c\` \*d\* \_e\_ \[f\](g) \<h\> \\ i j"
    assert markdown_inline("turn-z-45 +X 1.5") == "turn-z-45 +X 1.5"


@given(ANY_TEXT)
@settings(max_examples=300, deadline=None)
def test_a_c_comment_text_cannot_end_the_comment_or_splice_a_line(text):
    safe = c_comment_text(text)
    assert safe.isascii() and "*/" not in safe and "/*" not in safe and "??" not in safe
    assert "\\" not in safe and "\n" not in safe and len(safe) <= 80


def cc_or_skip() -> str:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    return cc


def test_c_string_literals_hold_every_hostile_text_byte_for_byte(tmp_path):
    cc = cc_or_skip()
    lines = ["#include <stdio.h>"]
    for i, text in enumerate(HOSTILE):
        lines.append(f"static const char s{i}[] = {c_string_literal(text)};")
    lines.append("int main(void) {")
    for i in range(len(HOSTILE)):
        lines.append(f"    fwrite(s{i}, 1, sizeof s{i} - 1, stdout); putchar(0xfe);")  # 0xfe: never in UTF-8
    lines.append("    return 0;\n}")
    (tmp_path / "t.c").write_text("\n".join(lines) + "\n")
    built = subprocess.run([cc, "-std=c99", "-trigraphs", "-Wall", "-Werror", str(tmp_path / "t.c"), "-o",
                            str(tmp_path / "t")], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    out = subprocess.run([str(tmp_path / "t")], capture_output=True, check=True).stdout
    assert out.split(b"\xfe")[:-1] == [t.encode("utf-8", "surrogateescape") for t in HOSTILE]


def test_c_string_literal_uses_octal_so_no_escape_swallows_a_hex_digit():
    assert c_string_literal("\x07EVIL") == '"\\007EVIL"' and c_string_literal("??/") == '"\\?\\?/"'


DOC = {"accel": {"accel_range_g": 2, "matrix": [[6e-5, 0, 0], [0, 6e-5, 0], [0, 0, 6e-5]], "offset": [0.0, 0.0, 0.0],
                 "matrix_std_error": [[1e-9] * 3] * 3, "offset_std_error": [1e-5] * 3},
       "dut": {"serial": "S"}, "procedure": "six-position", "run_outcome": "PASS", "created": "2026-01-01T00:00:00Z",
       "software": {"version": "0.1.0"}}


def test_no_text_field_of_a_logged_calibration_injects_code_into_the_header(tmp_path):
    cc = cc_or_skip()
    doc = copy.deepcopy(DOC)
    doc["dut"]["serial"] = "X */ int injected_serial = 1; /*"
    doc["procedure"] = "p */ int injected_procedure = 1; /*"
    doc["run_outcome"] = "PASS */ int injected_outcome = 1; /*"
    doc["created"] = "\n#define injected_created 1\n"
    doc["software"]["version"] = "1 */ int injected_version = 1; /* ??/"
    (tmp_path / "calibration.h").write_text(calibration_header(doc))
    (tmp_path / "t.c").write_text('#include "calibration.h"\n#ifdef injected_created\n#error injected\n#endif\n'
                                  "const float *use = &ACCEL_CAL_MATRIX[0][0];\n"
                                  "const float *use2 = ACCEL_CAL_OFFSET;\n"
                                  "const float *use3 = &ACCEL_CAL_MATRIX_STD_ERROR[0][0];\n"
                                  "const float *use4 = ACCEL_CAL_OFFSET_STD_ERROR;\n")
    built = subprocess.run([cc, "-std=c99", "-trigraphs", "-Wall", "-Werror", "-c", str(tmp_path / "t.c"), "-o",
                            str(tmp_path / "t.o")], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    if shutil.which("nm"):
        assert "injected" not in subprocess.run(["nm", str(tmp_path / "t.o")], capture_output=True, text=True).stdout


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "1); int injected = (1", None, True])
def test_a_calibration_number_that_is_not_a_finite_number_makes_no_header(bad):
    doc = copy.deepcopy(DOC)
    doc["accel"]["offset"] = [0.0, bad, 0.0]
    with pytest.raises(ValueError, match="not a finite number"):
        calibration_header(doc)
