"""`synth reproduce`: the report carries the expected numbers (parsed back), not just files."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def analysis_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    r = subprocess.run([sys.executable, "-m", "synth.cli", "reproduce", "--out", str(out), "--sections",
                        "analysis_section,kappa_section"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def test_report_files_exist_and_html_is_self_contained(analysis_report):
    for name in ("report.md", "report.html", "report.json", "fig6_nyquist.png", "fig8_dm_kappa.png",
                 "fig9_s_kappa.png"):
        assert (analysis_report / name).stat().st_size > 0
    html = (analysis_report / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 3
    assert "<table>" in html


def test_report_numbers_match_the_paper(analysis_report):
    report = json.loads((analysis_report / "report.json").read_text())
    numbers = report["analysis"]
    assert numbers["C3"]["delay_margin"] == pytest.approx(0.1602, abs=1e-4)
    assert 0.147 <= numbers["1.09 C3"]["delay_margin"] <= 0.150
    assert numbers["Co1"]["delay_margin"] == pytest.approx(0.0021, abs=1e-4)
    assert numbers["Co1"]["peak_sensitivity"] == pytest.approx(5.6231, rel=0.01)
    assert numbers["fig6_encirclements"] == 2
    sweep = report["kappa"]["kappa_sweep"]
    assert sweep["kappa"][0] == 1.0 and sweep["delay_margin"][0] == pytest.approx(0.1602, abs=1e-4)


def test_report_markdown_table_has_our_numbers(analysis_report):
    md = (analysis_report / "report.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| C3 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[2]) == pytest.approx(0.1602, abs=1e-4)
    assert re.search(r"encircles -1 \*\*\+2\*\*", md)


def test_unknown_section_is_a_one_line_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "synth.cli", "reproduce", "--out", str(tmp_path), "--sections",
                        "nope"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
