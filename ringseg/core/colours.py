"""The colours every view shares: one per action class, the colours of label-free groups, and the board's.

The viewer (``viewer/timeline.py``, ``viewer/scene.py``), the report (``ringseg.report``), the skills
figures and the twin's board description (``twin/board_urdf.py``) take them from here, so an action,
a group and the board have the same colour on every page and in the twin's camera frames.
"""

from __future__ import annotations

import re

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

#: The base plate's colour (RGB, 0..1): the twin's board URDF material and the viewer's board.
BOARD_RGB: tuple[float, float, float] = (0.55, 0.7, 0.55)


def group_color(name: str) -> str:
    """The colour of a label-free group, from the number its name ends with (``"group 3"``,
    ``"group3"``): ``GROUP_COLORS[number % 10]``; :data:`OTHER_COLOR` for a name without one."""
    m = re.search(r"(\d+)$", name)
    return GROUP_COLORS[int(m.group(1)) % len(GROUP_COLORS)] if m else OTHER_COLOR
