"""The ACT benchmark tasks of the bimanual ALOHA scene: initial object poses and the staged 0–4 reward.

The reward stages follow gym-aloha 0.1.5's contact rules (success = 4), re-implemented here on contact geom
ids so they cost a few microseconds per evaluation:

- transfer cube: 1 right finger touches the box; 2 ... and the box is off the table (lifted); 3 the left finger
  touches the box; 4 ... and the box is off the table (handed over in the air).
- insertion: 1 both grippers touch their object (left: socket, right: peg); 2 ... and neither object touches the
  table; 3 the peg touches the socket with both objects off the table; 4 the peg touches the pin (inserted).

Only the gym-aloha "left" finger geom of the right gripper and vice versa take part, as in the original.
Poses drawn from a seed use ``np.random.RandomState(seed)`` with the same ranges and draw order as gym-aloha,
so seed ``s`` gives the same cube/peg/socket pose as ``gym_aloha`` ``reset(seed=s)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from uttg_collect.envs.contacts import ContactSet
from uttg_collect.envs.poses import IDENTITY_QUAT, uniform_position

RIGHT_FINGER = "vx300s_right/10_right_gripper_finger"
LEFT_FINGER = "vx300s_left/10_left_gripper_finger"
TABLE = "table"
SOCKET_WALLS = ("socket-1", "socket-2", "socket-3", "socket-4")

#: drop height of the objects at reset (they fall 3 cm onto the table, as in gym-aloha)
OBJECT_Z = 0.05


def _geom(model: mujoco.MjModel, name: str) -> int:
    return int(model.geom(name).id)


class TransferCubeReward:
    """Staged reward of the transfer-cube task (see module doc)."""

    max_reward = 4

    def __init__(self, model: mujoco.MjModel) -> None:
        self.box = _geom(model, "red_box")
        self.left = _geom(model, LEFT_FINGER)
        self.right = _geom(model, RIGHT_FINGER)
        self.table = _geom(model, TABLE)

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> int:
        contacts = ContactSet(model, data)
        touch_right = contacts.touching(self.box, self.right)
        touch_left = contacts.touching(self.box, self.left)
        on_table = contacts.touching(self.box, self.table)
        if touch_left:
            return 3 if on_table else 4
        if touch_right:
            return 1 if on_table else 2
        return 0


class InsertionReward:
    """Staged reward of the peg-in-socket task (see module doc)."""

    max_reward = 4

    def __init__(self, model: mujoco.MjModel) -> None:
        self.peg = _geom(model, "red_peg")
        self.pin = _geom(model, "pin")
        self.walls = tuple(_geom(model, name) for name in SOCKET_WALLS)
        self.left = _geom(model, LEFT_FINGER)
        self.right = _geom(model, RIGHT_FINGER)
        self.table = _geom(model, TABLE)

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> int:
        contacts = ContactSet(model, data)
        if contacts.touching(self.peg, self.pin):
            return 4
        airborne = not contacts.touching(self.peg, self.table) and not contacts.any_pair(self.walls, self.table)
        if contacts.any(self.peg, self.walls) and airborne:
            return 3
        both_held = contacts.touching(self.peg, self.right) and contacts.any_pair(self.walls, self.left)
        if both_held:
            return 2 if airborne else 1
        return 0


def sample_cube(rng: np.random.RandomState) -> dict[str, np.ndarray]:
    position = uniform_position(rng, [0.0, 0.4, OBJECT_Z], [0.2, 0.6, OBJECT_Z])
    return {"cube_pose": np.concatenate([position, IDENTITY_QUAT])}


def sample_peg_socket(rng: np.random.RandomState) -> dict[str, np.ndarray]:
    peg = uniform_position(rng, [0.1, 0.4, OBJECT_Z], [0.2, 0.6, OBJECT_Z])
    socket = uniform_position(rng, [-0.2, 0.4, OBJECT_Z], [-0.1, 0.6, OBJECT_Z])
    return {"peg_pose": np.concatenate([peg, IDENTITY_QUAT]), "socket_pose": np.concatenate([socket, IDENTITY_QUAT])}


@dataclass(frozen=True)
class AlohaTask:
    """One ACT task: its MJCF in gym-aloha, the free joint of each object (by pose keyword), reward, sampler."""

    name: str
    xml: str
    objects: Mapping[str, str]  # pose keyword -> free joint name
    reward: Callable[[mujoco.MjModel], Callable[[mujoco.MjModel, mujoco.MjData], int]]
    sample: Callable[[np.random.RandomState], dict[str, np.ndarray]]


ALOHA_TASKS: dict[str, AlohaTask] = {
    "transfer_cube": AlohaTask(
        name="transfer_cube",
        xml="bimanual_viperx_transfer_cube.xml",
        objects={"cube_pose": "red_box_joint"},
        reward=TransferCubeReward,
        sample=sample_cube,
    ),
    "insertion": AlohaTask(
        name="insertion",
        xml="bimanual_viperx_insertion.xml",
        objects={"peg_pose": "red_peg_joint", "socket_pose": "blue_socket_joint"},
        reward=InsertionReward,
        sample=sample_peg_socket,
    ),
}
