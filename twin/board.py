"""The board of a twin world: the base plate, an invisible table under it, the pegs and the rings,
loaded into a PyBullet client from the URDF files generated for a scene's dimensions."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pybullet as pb

from ringseg.core.model import COLORS
from ringseg.io.scene import Scene
from twin.board_urdf import BoardDims, board_files
from twin.urdf_generate import write_files

#: Colours (r, g, b, a) of the pegs and rings; grey pegs share one.
PEG_RGBA = {"red": (0.85, 0.1, 0.1, 1), "green": (0.1, 0.7, 0.2, 1), "blue": (0.1, 0.25, 0.9, 1),
            "yellow": (0.95, 0.85, 0.1, 1), "grey": (0.55, 0.55, 0.55, 1)}


@dataclass(frozen=True)
class Board:
    """PyBullet body ids of a loaded board: ``plate``, ``table``, ``pegs`` peg id -> body, ``rings``
    colour -> body (at the scene's start layout)."""

    plate: int
    table: int
    pegs: dict[str, int]
    rings: dict[str, int]

    def names(self) -> dict[int, str]:
        """Body id -> object name (``base``, ``table``, ``peg:<id>``, ``ring:<colour>``)."""
        out = {self.plate: "base", self.table: "table"}
        out.update({body: f"peg:{pid}" for pid, body in self.pegs.items()})
        out.update({body: f"ring:{c}" for c, body in self.rings.items()})
        return out


def board_dims(scene: Scene) -> BoardDims:
    """The generator's dimensions of ``scene``'s board objects."""
    x, y, t = scene.plate_size
    return BoardDims(plate_x=x, plate_y=y, plate_thickness=t, peg_radius=scene.peg_radius,
                     peg_height=scene.peg_height, ring_radius=scene.ring_radius, tube_radius=scene.tube_radius)


def load_board(client: int, scene: Scene, folder: Path) -> Board:
    """Write the board's URDF files into ``folder`` and load plate, table, pegs and rings (in that
    order) into ``client``, the rings where the scene's layout starts them."""
    write_files(folder, board_files(board_dims(scene)))
    c = client
    plate = pb.loadURDF(str(folder / "base_plate.urdf"), useFixedBase=True, physicsClientId=c)
    # a table under the plate catches rings that fall off its edge
    shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
    table = pb.createMultiBody(0, shape, basePosition=[0, 0, -scene.plate_size[2]], physicsClientId=c)
    pb.changeVisualShape(table, -1, rgbaColor=[0, 0, 0, 0], physicsClientId=c)  # invisible, not drawn
    pegs: dict[str, int] = {}
    for pid, tip in scene.pegs.items():
        body = pb.loadURDF(str(folder / "peg.urdf"), basePosition=[tip[0], tip[1], 0.0], useFixedBase=True,
                           physicsClientId=c)
        pb.changeVisualShape(body, -1, rgbaColor=PEG_RGBA[pid.rstrip("0123456789")], physicsClientId=c)
        pegs[pid] = body
    rings: dict[str, int] = {}
    for color in COLORS:
        body = pb.loadURDF(str(folder / "ring.urdf"), basePosition=list(scene.initial_ring_center(color)),
                           physicsClientId=c)
        pb.changeVisualShape(body, -1, rgbaColor=PEG_RGBA[color], physicsClientId=c)
        pb.changeDynamics(body, -1, lateralFriction=0.6, rollingFriction=1e-4, spinningFriction=1e-4,
                          linearDamping=0.1, angularDamping=0.1, physicsClientId=c)
        rings[color] = body
    return Board(plate=plate, table=table, pegs=pegs, rings=rings)
