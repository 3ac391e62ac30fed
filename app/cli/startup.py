"""What a command-line process sets up before the planner runs, for a quicker start.

A command is one short process: the figures of the issue-24 bench (``bench/cli_bench.py``)
say where its start-up goes. Two costs are outside the planner's own code:

- **BLAS threads.** OpenBLAS (numpy's, and scipy's for the compiled kernels) starts a thread
  per core when it is loaded, and those threads spin: ~0.1 s of CPU each time, for matrices
  of 7 × 6 that one thread multiplies faster. :func:`single_threaded_blas` asks for one thread
  unless the user chose (``OPENBLAS_NUM_THREADS``); it must run before numpy is imported.
- **scipy.linalg in numba's start.** When the kernels' target is initialised, numba checks
  that a BLAS is there by importing ``scipy.linalg.cython_blas``, and so the whole of
  ``scipy.linalg`` (~0.15 s: its array-API layer clones numpy, f2py and numpy.testing
  included). The kernels need only the two Cython modules' function pointers.
  :func:`preload_numba_blas` loads those two extension modules alone, so that numba finds
  them; a later ``import scipy.linalg`` works as ever. ``plan`` runs it only if numba is
  imported at all (its kernels run interpreted first: :func:`planner.resolved_rate.prefer_kernels`).
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path

__all__ = ["preload_numba_blas", "single_threaded_blas"]

_BLAS_MODULES = ("scipy.linalg.cython_blas", "scipy.linalg.cython_lapack")


def single_threaded_blas() -> None:
    """One OpenBLAS thread for this process and its children, unless set already."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def preload_numba_blas() -> None:
    """Load scipy's Cython BLAS and LAPACK modules without the rest of ``scipy.linalg``
    (a no-op once scipy.linalg or numba's kernels are loaded; on any failure numba imports
    scipy.linalg itself, as it would have)."""
    if "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        return
    with contextlib.suppress(Exception):
        spec = importlib.util.find_spec("scipy")  # finds the package without importing it
        if spec is None or spec.origin is None:
            return
        folder = Path(spec.origin).parent / "linalg"
        for name in _BLAS_MODULES:
            if name in sys.modules:
                continue
            stem = name.rsplit(".", 1)[1]
            paths = [folder / f"{stem}{s}" for s in importlib.machinery.EXTENSION_SUFFIXES]
            path = next((p for p in paths if p.is_file()), None)
            if path is None:
                return
            loader = importlib.machinery.ExtensionFileLoader(name, str(path))
            module_spec = importlib.util.spec_from_file_location(name, path, loader=loader)
            if module_spec is None:
                return
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[name] = module
            try:
                loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
