"""Compiled (numba) kernels of the per-step path. They sit above ``task`` in the layers: each
reads its offsets from the reference's named layouts (``task.observation``, ``task.reward``,
``dynamics``) as compile-time constants, guarded against numba's stale on-disk cache by
:mod:`.layouts`.

Nothing here compiles, or imports numba, when the package is imported: :mod:`..backend`
resolves the setting and picks each part's form, and each kernel module is imported (and
compiled on first call, with numba's on-disk cache) only when a world runs on the ``numba``
backend. The numpy implementations elsewhere are the reference these kernels are tested against
(``tests/kernels/``; every registry entry in
``tests/kernels/test_agreement_over_registries.py``).
"""
