"""Importing paperlib, every submodule and its setup leaves the slow imports for first use.

python-control, scipy.signal, scipy.stats and scipy.optimize each cost 0.5-2 s to
import; a notebook that does not need them should not pay for them.
"""

import subprocess
import sys

SLOW = ("control", "scipy.signal", "scipy.stats", "scipy.optimize")


def _loaded_after(code):
    probe = f"\nimport sys\nprint(' '.join(m for m in {SLOW!r} if m in sys.modules) or '-')"
    out = subprocess.run([sys.executable, "-c", code + probe], capture_output=True, text=True,
                         check=True)
    return set(out.stdout.splitlines()[-1].split()) - {"-"}


def test_setup_and_every_submodule_import_none_of_the_slow_libraries():
    code = ("import importlib\nimport paperlib as pl\npl.setup()\n"
            "for name in pl.SUBMODULES:\n    importlib.import_module('paperlib.' + name)")
    assert _loaded_after(code) == set()


def test_the_first_transfer_function_imports_python_control():
    assert "control" in _loaded_after(
        "import paperlib as pl\nG = pl.PAPER_MODEL.theta_tf(single_input=True)")


def test_the_loop_critical_gain_needs_no_python_control():
    loaded = _loaded_after("import paperlib as pl\nfrom paperlib.orientation import stability\n"
                           "stability.loop_critical_gain(pl.PAPER_MODEL)")
    assert "control" not in loaded
