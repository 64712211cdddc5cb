"""The paper, figure by figure, through vrheo's boundary-condition rheometer.

``vrheo reproduce ITEM [--quick]`` runs one item and writes its table and
figure (``vrheo.reproduce.core``); docs/paper.md shows the recorded full runs
beside the paper.
"""

from __future__ import annotations

from pathlib import Path

from .core import Item, ItemResult, write_item
from .extension import FIG7, STAGNATION
from .fig3 import ITEM as FIG3A
from .fig3 import ITEM_BC as FIG3BC
from .fig4 import ITEM as FIG4
from .fig9 import ITEM as FIG9
from .fig10 import ITEM as FIG10
from .fig11 import FIG11
from .fig12 import FIG12
from .shear import FIG5, FIG6
from .threed import ITEM as THREED
from .threed_melt import ITEM as THREED_MELT

#: every item, by name
ITEMS: dict[str, Item] = {
    i.name: i
    for i in (
        FIG3A,
        FIG3BC,
        FIG4,
        FIG5,
        FIG6,
        FIG7,
        FIG9,
        FIG10,
        FIG11,
        FIG12,
        STAGNATION,
        THREED,
        THREED_MELT,
    )
}


def run_item(name: str, out: Path, quick: bool = False, workers: int = 1) -> ItemResult:
    """Run item ``name`` into ``out`` and write its table and figure."""
    item = ITEMS[name]
    out.mkdir(parents=True, exist_ok=True)
    result = item.run(quick, out, workers)
    write_item(item, result, out, quick)
    return result


__all__ = ["ITEMS", "Item", "ItemResult", "run_item"]
