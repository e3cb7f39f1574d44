"""``import paperlib`` and its setup do not import python-control; the first transfer function does."""

import subprocess
import sys


def _modules_after(code):
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\n"
                          "print(' '.join(m for m in ('control', 'scipy.optimize') if m in sys.modules))"],
                         capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_setup_and_figures_do_not_import_python_control():
    loaded = _modules_after("import paperlib as pl\npl.setup()\nimport paperlib.figures")
    assert "control" not in loaded


def test_the_first_transfer_function_imports_it():
    loaded = _modules_after("import paperlib as pl\nG = pl.PAPER_MODEL.theta_tf(single_input=True)")
    assert "control" in loaded
