"""The notebooks run end to end with tiny settings (JSPH_NB_SMALL=1), are committed without outputs,
and their own physical checks pass (each ends with asserts and prints a "CHECK OK" line)."""

import os

import nbclient  # in the "test" extra: a missing notebook runner is an error, not a skip
import nbformat
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTEBOOKS = ("01_settling_disc.ipynb", "02_calibrate_V.ipynb", "03_sweep.ipynb",
             "04_calibrate_sphere_3d.ipynb")


def _read(name):
    return nbformat.read(os.path.join(ROOT, "notebooks", name), as_version=4)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_is_stored_without_outputs(name):
    nb = _read(name)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, (name, cell.source[:60])


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_and_its_check_passes(name, tmp_path, monkeypatch):
    monkeypatch.setenv("JSPH_NB_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # kernel "python3": jupyter_client replaces the kernelspec's "python" by this interpreter
    nb = _read(name)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=300,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError on any failing cell, asserts included
    text = "".join(out.get("text", "") for cell in nb.cells if cell.cell_type == "code"
                   for out in cell.outputs if out.get("output_type") == "stream")
    assert "small settings" in text, text[-2000:]  # JSPH_NB_SMALL reached the kernel
    assert "CHECK OK" in text, text[-2000:]
