"""The base class of lola's Drake systems written in Python."""

from pydrake.systems.framework import LeafSystem


class LolaLeafSystem(LeafSystem):
    """A ``LeafSystem`` that tells pybind11 once that Python does not override
    ``DoGetWitnessFunctions``.

    Drake's simulator asks every system for its witness functions at every step. For a
    system written in Python, pybind11 first looks for a Python override of the method;
    pydrake does not bind ``DoGetWitnessFunctions``, so the lookup fails, raising and
    clearing an ``AttributeError``, at every step and for every system (about 2 % of the
    walk's time). When the name holds a C++ function instead, pybind11 records that the
    method is not overridden and never looks again; Drake's own implementation (no
    witness functions) runs. ``GetWitnessFunctions`` is that function's public binding,
    so the attribute also means what its name says when called from Python. A subclass
    that defines ``DoGetWitnessFunctions`` in Python overrides it as usual.
    """

    DoGetWitnessFunctions = LeafSystem.GetWitnessFunctions
