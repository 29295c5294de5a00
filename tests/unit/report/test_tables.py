"""The report's document model: the same blocks give report.md and report.html."""

import math

import pandas as pd

from pyrotwin.report.tables import Document, fmt_num, write_csv


def test_fmt_num_significant_digits_and_specials():
    assert fmt_num(12.3456) == "12.35"
    assert fmt_num(-2e-9) == "-2.000e-09"
    assert fmt_num(math.nan) == "–" and fmt_num(math.inf) == "∞" and fmt_num(True) == "yes"
    assert fmt_num("P_ph") == "P_ph"


def test_markdown_and_html_carry_the_same_blocks(tmp_path):
    doc = Document("Demo <report>")
    doc.heading("1. Gains")
    doc.paragraph("SIMC with `tauc` = **theta**.")
    doc.table(pd.DataFrame({"loop": ["P_ph-X_O2_Ca"], "Kp": [-3.7e4]}), caption="Gains.")
    doc.figure("fig.png", "A caption.")
    doc.bullets(["one", "two"])
    md, page = doc.write(tmp_path)
    text = md.read_text()
    assert "| loop | Kp |" in text and "| P_ph-X_O2_Ca | -3.7e+04 |" in text
    assert "![fig.png](fig.png)" in text and "- two" in text
    html = page.read_text()
    assert html.startswith("<!DOCTYPE html>") and "Demo &lt;report&gt;" in html
    assert '<img src="fig.png"' in html and "<code>tauc</code>" in html
    assert "<strong>theta</strong>" in html and '<td class="text">P_ph-X_O2_Ca</td>' in html
    assert doc.figures == ["fig.png"]
    assert not list(tmp_path.glob(".*.tmp"))


def test_write_csv_is_atomic_and_plain(tmp_path):
    path = write_csv(tmp_path / "a.csv", pd.DataFrame({"x": [1.0, 2.0]}))
    assert path.read_text().splitlines() == ["x", "1.0", "2.0"]
    assert (path.stat().st_mode & 0o777) != 0o600  # the usual file mode, not mkstemp's
