"""lola.systems.leaf_system: every lola system tells pybind11 it does not override
DoGetWitnessFunctions, and Drake's own implementation (no witness functions) runs."""

import importlib
import pkgutil

from pydrake.systems.framework import LeafSystem

import lola
from lola.systems.leaf_system import LolaLeafSystem


def _lola_leaf_systems():
    for info in pkgutil.walk_packages(lola.__path__, "lola."):
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if (isinstance(obj, type) and issubclass(obj, LeafSystem)
                    and obj.__module__ == module.__name__):
                yield obj


def test_every_lola_system_derives_from_lola_leaf_system():
    systems = list(_lola_leaf_systems())
    assert len(systems) >= 10
    assert [s.__name__ for s in systems if not issubclass(s, LolaLeafSystem)] == []


def test_the_witness_hook_is_drakes_own_and_finds_none():
    # A C++-bound function: pybind11 then takes the method as not overridden in Python.
    assert LolaLeafSystem.DoGetWitnessFunctions is LeafSystem.GetWitnessFunctions

    class Probe(LolaLeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareDiscreteState(1)

    probe = Probe()
    context = probe.CreateDefaultContext()
    assert probe.GetWitnessFunctions(context) == []
    assert probe.DoGetWitnessFunctions(context) == []


def test_a_subclass_can_still_define_witness_functions():
    from pydrake.systems.framework import WitnessFunctionDirection

    class Falling(LolaLeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareContinuousState(1)
            self.witness = self.MakeWitnessFunction(
                "below half", WitnessFunctionDirection.kPositiveThenNonPositive,
                lambda context: context.get_continuous_state_vector().GetAtIndex(0) - 0.5)

        def DoGetWitnessFunctions(self, context):
            return [self.witness]

    system = Falling()
    witnesses = system.GetWitnessFunctions(system.CreateDefaultContext())
    assert len(witnesses) == 1 and witnesses[0] is system.witness
