"""The numerics core: one implementation of each kernel that the rest of synth uses.

Nothing in :mod:`synth.core` imports from the rest of the package; every other
layer may import from it (see ``ARCHITECTURE.md``).

Modules
-------
status       the status vocabulary of every result (one ``Enum`` per kind of result)
serialize    the one conversion of results to strict JSON
realization  the companion (controllable canonical) realization and diagonal balancing
balance      square-root balanced truncation of stable realizations
norms        the H-infinity norm (Boyd-Balakrishnan-Bruinsma-Steinbuch) and the imaginary-axis test
scaling      characteristic frequencies of systems, for normalizing solvers

The matrix exponential is :func:`scipy.linalg.expm` (faster than a hand-written
Padé-13 on synth's small matrices and as accurate; measured when the core was
introduced).
"""
