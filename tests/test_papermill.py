"""A parameterised run: papermill injects a parameter and the notebook uses it.

Notebook 10 reruns with another model gain error (its ``gain_error``
parameter, used by the delay-mismatch sweep of section 4) into a temporary
folder, with its figures written there too (``PAPERLIB_FIGURES``).
"""

import re
from pathlib import Path

import nbformat
import pytest

papermill = pytest.importorskip("papermill")

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOK = NOTEBOOKS / "11_what_if.ipynb"
MARKER = "with the right delay"          # the printed IAE lines of section 4


def _printed(nb, marker):
    """The stream text of the first code cell whose output contains ``marker``."""
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        text = "".join(o.get("text", "") for o in cell.get("outputs", [])
                       if o.get("output_type") == "stream")
        if marker in text:
            return text
    raise AssertionError(f"no printed output contains {marker!r}")


def _iae(text):
    """(perfect model, with gain error) IAE pairs of the printed lines."""
    return re.findall(r"IAE ([0-9.]+) with the right delay, ([0-9.]+) with a", text)


def test_parameterised_run_uses_the_injected_parameter(tmp_path, monkeypatch):
    monkeypatch.setenv("PAPERLIB_FIGURES", str(tmp_path / "figures"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    out = tmp_path / "10_gain_error.ipynb"
    # Each cell of notebook 11 takes a few seconds; the limits make a kernel that stops
    # answering fail this test instead of leaving it waiting (papermill waits forever
    # by default).
    papermill.execute_notebook(str(NOTEBOOK), str(out), parameters={"gain_error": 0.5},
                               kernel_name="python3", cwd=str(NOTEBOOKS), progress_bar=False,
                               start_timeout=120, execution_timeout=120)
    ran = nbformat.read(out, as_version=4)
    committed = nbformat.read(NOTEBOOK, as_version=4)

    injected = [c for c in ran.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert len(injected) == 1 and "gain_error = 0.5" in injected[0].source
    tags = [c.metadata.get("tags", []) for c in ran.cells]
    assert tags.index(["injected-parameters"]) == tags.index(["parameters"]) + 1

    new, old = _printed(ran, MARKER), _printed(committed, MARKER)
    assert "+50% gain error" in new and "+20% gain error" in old
    assert new != old
    # the IAE with the gain error moved; the one with a perfect model did not
    iae_new, iae_old = _iae(new), _iae(old)
    assert len(iae_new) == len(iae_old) == 3                   # one line per controller
    assert [a[0] for a in iae_new] == [b[0] for b in iae_old]
    assert any(a[1] != b[1] for a, b in zip(iae_new, iae_old, strict=True))

    written = {p.name for p in (tmp_path / "figures").glob("*.png")}
    assert "nb11_delay_mismatch.png" in written
    assert (tmp_path / "figures" / "summary" / "11_what_if.json").exists()
