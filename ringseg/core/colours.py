"""The colours every view shares: one per action class, and the colours of label-free groups.

The viewer (``viewer/timeline.py``), the report (``ringseg.report``) and the skills figures import them
from here, so an action has the same colour on every page.
"""

from __future__ import annotations

#: Colours of the six action classes (CSS hex), in ``ACTIONS`` order.
ACTION_COLORS: dict[str, str] = {
    "move_ring": "#1f77b4", "move_peg": "#ff7f0e", "move_center": "#2ca02c",
    "grasp": "#9467bd", "extract": "#8c564b", "release": "#e377c2",
}
#: The colour of a class that is not one of the six actions.
OTHER_COLOR = "#7f7f7f"

#: Colours of the unsupervised mode's label-free groups: none of them is an action's colour.
GROUP_COLORS: tuple[str, ...] = (
    "#17becf", "#bcbd22", "#393b79", "#e7ba52", "#637939", "#525252", "#dbdb8d", "#c7c7c7",
    "#9edae5", "#b5cf6b",
)
