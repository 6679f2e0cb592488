"""The rendered block diagram of a scenario: Drake's Graphviz source of the walking Diagram
(built without Meshcat), drawn by Graphviz's ``dot`` into an SVG that carries the source's
hash, so that a test can tell when the SVG no longer shows the code's diagram.

    python -m lola.block_diagram          # diagrams/push_recovery.svg

Rendering needs Graphviz's ``dot`` on the PATH (e.g. ``apt-get install graphviz``);
:func:`graphviz_source` and :func:`svg_stamp` do not.
"""

import argparse
import hashlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

from lola.diagram import build_walk_diagram
from lola.scenario import DIAGRAMS_DIR, REPO_ROOT, load_scenario

#: The scenario drawn by default and the SVG it is drawn into.
DEFAULT_SCENARIO = DIAGRAMS_DIR / "push_recovery.yaml"
DEFAULT_SVG = DIAGRAMS_DIR / "push_recovery.svg"
#: Subsystem levels drawn: the top level's systems and, for a subdiagram, its systems.
DEFAULT_MAX_DEPTH = 2
#: The command that regenerates DEFAULT_SVG (printed by the staleness test).
REGENERATE_COMMAND = "python -m lola.block_diagram"

_HASH_COMMENT = "<!-- lola block diagram: {scenario}, max_depth {max_depth}, " \
                "graphviz source sha256 {digest} -->"
_HASH_PATTERN = re.compile(
    r"lola block diagram: (\S+), max_depth (\d+), graphviz source sha256 ([0-9a-f]{64})")


def normalized_graphviz(diagram, max_depth: int = DEFAULT_MAX_DEPTH) -> str:
    """Drake's Graphviz source of ``diagram`` with the process-dependent parts replaced:
    the systems' Graphviz ids (``s12``, ``cluster34diagram``, ``clusters34in``, ``_34``:
    their system ids,
    which count the systems made before in the process) are numbered in the order they
    first appear, object addresses in default names (``@0000...``) become ``@``, and each
    block of edges is sorted (Drake lists a diagram's connections in an order that changes
    from process to process)."""
    source = diagram.GetGraphvizString(max_depth=max_depth)
    number: dict[str, str] = {}

    def renumber(match: re.Match) -> str:
        system_id = number.setdefault(match.group(2), str(len(number)))
        return f"{match.group(1)}id{system_id}"

    source = re.sub(r"(?<![A-Za-z0-9])(clusters|cluster|s|_)(\d+)", renumber, source)
    source = re.sub(r"@[0-9a-fA-F]{8,16}", "@", source)
    lines, edges = [], []
    for line in source.splitlines(keepends=True) + [""]:
        if " -> " in line:
            edges.append(line)
            continue
        lines += sorted(edges) + [line]
        edges = []
    return "".join(lines)


def graphviz_source(scenario_path: str | Path = DEFAULT_SCENARIO,
                    max_depth: int = DEFAULT_MAX_DEPTH) -> str:
    """The normalized Graphviz source of the scenario's walking Diagram (no Meshcat)."""
    built = build_walk_diagram(load_scenario(scenario_path))
    return normalized_graphviz(getattr(built, "diagram", built), max_depth)


def source_hash(source: str) -> str:
    """SHA-256 (hex) of a Graphviz source."""
    return hashlib.sha256(source.encode("utf-8")).hexdigest()


def svg_stamp(svg_path: str | Path) -> tuple[str, int, str] | None:
    """What :func:`render_svg` wrote into an SVG: (scenario path relative to the
    repository, max_depth, the Graphviz source's SHA-256), or None without it."""
    match = _HASH_PATTERN.search(Path(svg_path).read_text(encoding="utf-8"))
    return (match.group(1), int(match.group(2)), match.group(3)) if match else None


def _display_path(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def render_svg(source: str, svg_path: str | Path, *, scenario_label: str,
               max_depth: int) -> None:
    """Draw ``source`` with ``dot -Tsvg`` into ``svg_path``, the source's hash in an XML
    comment after the XML declaration. Raises RuntimeError when ``dot`` is missing."""
    dot = shutil.which("dot")
    if dot is None:
        raise RuntimeError("Graphviz's dot is not on the PATH (e.g. apt-get install graphviz)")
    svg = subprocess.run([dot, "-Tsvg"], input=source, capture_output=True, text=True,
                         check=True).stdout
    comment = _HASH_COMMENT.format(scenario=scenario_label, max_depth=max_depth,
                                   digest=source_hash(source))
    head, sep, rest = svg.partition("?>")  # after <?xml ...?>, where comments may stand
    svg = f"{head}{sep}\n{comment}{rest}" if sep else f"{comment}\n{svg}"
    Path(svg_path).write_text(svg, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO,
                        help="scenario file (default: %(default)s)")
    parser.add_argument("--output", type=Path, default=DEFAULT_SVG,
                        help="SVG to write (default: %(default)s)")
    parser.add_argument("--max-depth", type=int, default=DEFAULT_MAX_DEPTH,
                        help="subsystem levels drawn (default: %(default)s)")
    parser.add_argument("--dot", type=Path, help="also write the Graphviz source here")
    args = parser.parse_args(argv)
    source = graphviz_source(args.scenario, args.max_depth)
    if args.dot is not None:
        args.dot.write_text(source, encoding="utf-8")
    try:
        render_svg(source, args.output, scenario_label=_display_path(args.scenario),
                   max_depth=args.max_depth)
    except RuntimeError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {args.output} (graphviz source sha256 {source_hash(source)[:16]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
