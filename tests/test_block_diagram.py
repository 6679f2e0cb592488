"""The rendered block diagram (diagrams/push_recovery.svg) shows the code's Diagram."""

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Gain

from lola.scenario import REPO_ROOT
from lola.block_diagram import (
    DEFAULT_SVG, REGENERATE_COMMAND, graphviz_source, normalized_graphviz, source_hash,
    svg_stamp)


def _small_diagram():
    """A source into a subdiagram (a gain between exported ports): the shapes of
    Graphviz ids Drake writes for leaf systems, diagrams and exported ports."""
    inner_builder = DiagramBuilder()
    gain = inner_builder.AddNamedSystem("gain", Gain(2.0, 1))
    inner_builder.ExportInput(gain.get_input_port(), "u")
    inner_builder.ExportOutput(gain.get_output_port(), "y")
    inner = inner_builder.Build()
    inner.set_name("inner")
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("source", ConstantVectorSource([1.0]))
    builder.AddSystem(inner)
    builder.Connect(source.get_output_port(), inner.get_input_port())
    return builder.Build()


def test_normalized_source_does_not_depend_on_systems_made_before():
    first = normalized_graphviz(_small_diagram())
    for _ in range(3):  # systems made in between move Drake's system ids
        Gain(1.0, 1)
    second_diagram = _small_diagram()
    assert second_diagram.GetGraphvizString() != _small_diagram().GetGraphvizString()
    assert normalized_graphviz(second_diagram) == first


def test_svg_is_current():
    stamp = svg_stamp(DEFAULT_SVG)
    regenerate = f"regenerate it with `{REGENERATE_COMMAND}` (needs Graphviz's dot)"
    assert stamp is not None, f"{DEFAULT_SVG} has no source hash: {regenerate}"
    scenario, max_depth, recorded = stamp
    current = source_hash(graphviz_source(REPO_ROOT / scenario, max_depth))
    assert current == recorded, f"{DEFAULT_SVG} shows another diagram than the code: {regenerate}"
