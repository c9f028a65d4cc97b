"""The notebooks run top to bottom at reduced size (SPHJAX_NOTEBOOK_SIZE=small).

Needs nbclient, nbformat and ipykernel (the dev extra); skipped without them.
"""
import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = pathlib.Path(__file__).resolve().parents[1] / "notebooks"


@pytest.mark.parametrize("name", ["quickstart", "sigma_sweep", "calibration"])
def test_notebook_runs_small(name, monkeypatch, tmp_path):
    monkeypatch.setenv("SPHJAX_NOTEBOOK_SIZE", "small")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    assert "SPHJAX_NOTEBOOK_SIZE" in nb.cells[1].source  # the parameter cell comes first
    client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any("small" in o.get("text", "") for o in outputs)
