"""The one numba switch: ``jit`` (numba's ``njit`` with the project's options) and :data:`AVAILABLE`.

Shared by the chain's core kernels (:mod:`catenaria.discretisation.kernels`)
and the physics terms' kernels (:mod:`catenaria.physics.terms`,
:mod:`catenaria.physics.fields`). Without numba, ``jit`` is the identity and
the chain falls back to its numpy reference.

The machine code is cached (``cache=True``, in ``__pycache__``); numba
keys each function's cache on its own source file, so a caller in another
file keeps its cached code after a callee it inlined has changed (editing
``imex/forces.py`` left ``imex.scheme.advance`` running the old forces):
after editing a kernel, delete the ``*.nbi`` / ``*.nbc`` files under
``src/``. An installed release is not affected: every file is new.
"""

from __future__ import annotations

try:
    from numba import njit as _njit
except ImportError:  # pragma: no cover - exercised by monkeypatching AVAILABLE
    AVAILABLE = False

    def jit(fn):
        return fn
else:
    AVAILABLE = True

    def jit(fn):
        # fastmath stays off: the kernels must round like the numpy reference; numpy's error
        # model (x / 0 = inf, as in the reference) spares a zero test at every division
        return _njit(cache=True, nogil=True, error_model="numpy")(fn)


#: loops over components run to this constant bound (and stop at ``dim``): a fixed trip count
#: lets LLVM unroll them, which the run-time ``dim`` (2 or 3) does not (~1.5x on the kernels)
MAXDIM = 3
