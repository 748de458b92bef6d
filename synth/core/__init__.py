"""The numerics core: one implementation of each kernel that the rest of synth uses.

Nothing in :mod:`synth.core` imports from the rest of the package; every other
layer may import from it (see ``ARCHITECTURE.md``).

Modules
-------
status     the status vocabulary of every result (one ``Enum`` per kind of result)
serialize  the one conversion of results to strict JSON
"""
