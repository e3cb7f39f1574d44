"""`import paperlib` and its setup leave python-control unimported; theta_tf loads it."""

import subprocess
import sys


def _loaded_after(code):
    probe = "\nimport sys\nprint('control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code + probe], capture_output=True, text=True,
                         check=True)
    return out.stdout.split()[-1] == "True"


def test_setup_and_figures_do_not_import_python_control():
    assert not _loaded_after("import paperlib as pl\npl.setup()\nimport paperlib.figures")


def test_the_first_transfer_function_imports_it():
    assert _loaded_after("import paperlib as pl\nG = pl.PAPER_MODEL.theta_tf(single_input=True)")
