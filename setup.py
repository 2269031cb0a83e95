"""Build step: ship elcaps's compiled numba kernels inside the wheel (docs/cold_start.md).

Everything else about the package is declared in pyproject.toml. This file only extends
setuptools' ``build_py``: after the modules are staged in ``build/lib``, a fresh process runs
``elcaps.cli.kernel_cache`` on them, which compiles every kernel (``elcaps warmup``) into the
``__pycache__`` folders beside the staged modules; the wheel carries them, so an installed
elcaps answers its first call without compiling. Editable installs are left alone (a working
tree fills its own cache), and ``ELCAPS_PRECOMPILE=0`` skips the step. If the step fails, the
wheel is built without compiled kernels and numba compiles them on first use, as before.
"""

import os
import subprocess
import sys
import time

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithKernels(build_py):
    """``build_py``, then compile the kernels into the staged package's numba cache."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False) or os.environ.get("ELCAPS_PRECOMPILE", "1") == "0":
            return
        root = os.path.abspath(self.build_lib)
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])
        print("elcaps build: compiling the kernels into the wheel (a few minutes; ELCAPS_PRECOMPILE=0 skips)",
              flush=True)
        t = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "elcaps.cli.kernel_cache", root], env=env, check=False)
        if done.returncode != 0:
            print(f"elcaps build: warning: compiling the kernels failed (exit status {done.returncode}); the wheel "
                  "has no compiled kernels and numba compiles them on first use", file=sys.stderr, flush=True)
        else:
            print(f"elcaps build: kernels compiled in {time.perf_counter() - t:.0f} s", flush=True)


setup(cmdclass={"build_py": BuildPyWithKernels})
