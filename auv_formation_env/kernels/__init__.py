"""Compiled (numba) kernels of the per-step path; the bottom layer, importing only numpy and numba.

Nothing here compiles, or imports numba, when the package is imported: :mod:`.backend` resolves
the setting, and each kernel module is imported (and compiled on first call, with numba's on-disk
cache) only when a world runs on the ``numba`` backend. The numpy implementations elsewhere are
the reference these kernels are tested against (tests/test_kernels_*.py).
"""
