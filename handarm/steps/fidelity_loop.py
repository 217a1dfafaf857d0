"""Step ``handarm fidelity-loop``: the closed loop on the measured resonance tables, scored out of sample.

The protocol is the library's (:func:`handarm.analysis.fidelity.protocol.run_loop`); this step writes what it
returns: the variants (``variants/<split>.toml``), ``loop.json``, ``loop.md`` and ``resonance_map.png`` in
``out_dir``.
"""

from __future__ import annotations

from pathlib import Path

from handarm.analysis.fidelity.pooling import oma_rows, pooled_rows
from handarm.analysis.fidelity.protocol import run_loop
from handarm.analysis.fidelity.result import LoopResult, LoopSettings
from handarm.analysis.fidelity.tables import paper_table4, table4_ranges
from handarm.core.io import prune, write_json, write_text
from handarm.fem.materials import resolve_parameters
from handarm.steps.fidelity_loop_report import loop_markdown


def fidelity_loop_step(out_dir: str | Path = "results/fidelity", *, params=None,
                       settings: LoopSettings | None = None, progress: bool = True) -> LoopResult:
    """Run the protocol, then write the variants, ``loop.json``, ``loop.md`` and the resonance map."""
    out_dir = Path(out_dir)
    result = run_loop(resolve_parameters(params), settings, progress=progress)
    for x in result.splits:
        write_text(out_dir / x.variant, x.variant_model.to_toml())
    prune(out_dir / "variants", {Path(x.variant).name for x in result.splits}, "*.toml")  # an earlier run's splits
    resonance_map(out_dir / "resonance_map.png", result)
    write_json(out_dir / "loop.json", result.as_dict())
    write_text(out_dir / "loop.md", loop_markdown(result))
    return result


def resonance_map(path: Path, result: LoopResult) -> Path:
    """The figure of where the models resonate against Table 4's ranges: the loop's start, the leave-one-out
    variants pooled (each location held out), the OMA fit and the first paper's FE (shoulder motion)."""
    from handarm.analysis.plots import resonance_map_figure

    models = {"start": result.start_rows, "leave one location out (held out)": pooled_rows(result.splits),
              "fitted on Table 5 OMA": oma_rows(result.splits),
              "paper FE, shoulder motion": paper_table4("shoulder_motion")}
    return resonance_map_figure(table4_ranges(), models, path, title="Table 4's measured resonance ranges and the "
                                "models' resonances (filled: matched one to one)")
