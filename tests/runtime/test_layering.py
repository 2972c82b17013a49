"""The runtime is the bottom floor: importing any of its modules loads no compiler code."""

import pkgutil
import subprocess
import sys

import mplan.runtime


def test_no_runtime_module_imports_the_compiler():
    names = sorted(m.name for m in pkgutil.iter_modules(mplan.runtime.__path__, "mplan.runtime."))
    assert "mplan.runtime.interpreter" in names and "mplan.runtime.simulator" in names
    code = ("import importlib, sys\n"
            f"for name in {names!r}: importlib.import_module(name)\n"
            "bad = sorted(k for k in sys.modules if k.startswith('mplan.compiler'))\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
