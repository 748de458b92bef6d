"""A Jupyter notebook run headless: the README's analysis, plots shown without ``%matplotlib inline``.

The notebook is built here with nbformat and executed by nbclient in a fresh ipykernel;
the assertions read the cells' outputs as a notebook front end would.
"""

import re

import pytest

from conftest import ROOT

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")


def readme_example() -> str:
    """The README's Python example (the first ``python`` block after "From Python:")."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    after = text[text.index("From Python:"):]
    return re.search(r"```python\n(.*?)```", after, re.S).group(1)


def outputs_of(cell) -> dict:
    """MIME type -> list of payloads over a cell's display and result outputs (errors raise)."""
    out: dict = {}
    for o in cell.outputs:
        assert o.output_type != "error", "\n".join(o.get("traceback", []))
        for mime, payload in o.get("data", {}).items():
            out.setdefault(mime, []).append(payload)
    return out


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    # the kernel's own default backend (matplotlib-inline) must be the one in charge,
    # as in a fresh Jupyter session: no backend forced from the environment
    mp.delenv("MPLBACKEND", raising=False)
    v4 = nbformat.v4
    cells = [
        v4.new_code_cell(f"import sys\nsys.path.insert(0, {str(ROOT)!r})  # this checkout\nimport synth\nsynth.__file__"),
        v4.new_code_cell(readme_example()),
        v4.new_code_cell("from synth.plots import nyquist_plot\nnyquist_plot(L, delay=0.1575);"),
        v4.new_code_cell("from synth.plots import bode_plot\n"
                         "bode_plot(C, L, delay=[0.0, 0.1575], label=['C3', 'P C3 e^{-0.1575 s}'], dB=True);"),
        v4.new_code_cell("from synth.placement import hmax_at_zero\nhmax_at_zero(1.281)"),
        v4.new_code_cell("from synth.plots import nyquist_response\nnyquist_response(L, delay=0.1575)"),
        # control: drawn with ax= on a figure outside pyplot, nothing is shown
        v4.new_code_cell("from synth.plots import new_figure\nnyquist_plot(L, delay=0.1575, ax=new_figure().add_subplot());"),
    ]
    nb = v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=120,
                                     resources={"metadata": {"path": str(tmp_path_factory.mktemp("nb"))}})
    try:
        client.execute()
    finally:
        mp.undo()
    return nb


def test_notebook_imports_this_checkout(executed):
    path = outputs_of(executed.cells[0])["text/plain"][0].strip("'\"")
    assert path.startswith(str(ROOT))


def test_readme_analysis_runs_and_its_plot_shows(executed):
    out = outputs_of(executed.cells[1])
    assert out.get("image/png"), "the README's nyquist_plot showed no figure"


@pytest.mark.parametrize("index, what", [(2, "nyquist_plot"), (3, "bode_plot")])
def test_plots_show_without_matplotlib_inline(executed, index, what):
    out = outputs_of(executed.cells[index])
    assert len(out.get("image/png", [])) == 1, what  # one figure, shown once
    assert "%matplotlib" not in executed.cells[index].source


def test_a_figure_outside_pyplot_is_not_shown(executed):
    """The control case: the image outputs above come from drawing through pyplot."""
    assert "image/png" not in outputs_of(executed.cells[6])


def test_results_render_as_html_tables(executed):
    out = outputs_of(executed.cells[4])
    html = out["text/html"][0]
    assert html.startswith("<table") and "<b>HmaxResult</b>" in html and "h_max" in html
    plain = out["text/plain"][0]
    assert re.fullmatch(r"HmaxResult\(h_max=0\.177\d+ s, status=ok, level=1, method=\w+\)", plain), plain
    out = outputs_of(executed.cells[5])
    assert "<b>NyquistResponseData</b>" in out["text/html"][0]
    assert out["text/plain"][0].startswith("NyquistResponseData(count=2, delay=0.1575 s")
