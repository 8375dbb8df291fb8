"""Franka pick-and-lift: top-down grasp of the cube, lift by 15 cm, hold.

Geometry (robot base frame ``panda_link0`` = the sim's world origin): the IK's TCP is example-robot-data's
``panda_hand_tcp`` (Franka Hand, 0.1034 m beyond the flange), but the sim carries a Robotiq 2F-85 whose pinch
point lies 4.55 cm further along the tool z axis; goals place that pinch point. The tool keeps the home
orientation (z down) turned about the world z axis to the cube's yaw, modulo 90° (the cube is symmetric).
"""

from __future__ import annotations

import numpy as np

from uttg_collect.sources.base import SceneView
from uttg_collect.sources.scripted.motion import Keyframe, Phase, point_of_tcp, rot_z, tcp_from_point, yaw_of_quat
from uttg_collect.sources.scripted.operator import Script

PINCH = np.array([0.0, 0.0, 0.0455])  # 2F-85 pinch point in the panda_hand_tcp frame
OPEN, CLOSED = 1.0, 0.0
#: home tool orientation: x forward, z down
DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
CUBE_REST_Z = 0.02
LIFT = 0.15


def grasp_rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    yaw = yaw_of_quat(quat_wxyz)
    yaw = (yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4  # the nearest of the four equivalent grasps
    return rot_z(yaw) @ DOWN


class FrankaPickScript(Script):
    env_names = ("franka_pick_cube",)
    num_end_effectors = 1
    num_grippers = 1

    def phases(self) -> list[Phase]:
        hold = lambda s, f: f  # noqa: E731
        return [
            Phase("open, above the cube", 1.5, self._pregrasp, wait="pose"),
            Phase("down to the cube", 1.0, self._grasp, wait="pose"),
            Phase("close", 0.6, lambda s, f: f.with_gripper(0, CLOSED), wait="grip"),
            Phase("lift", 1.2, self._lift, wait="pose"),
            Phase("hold", 1.5, hold),
        ]

    @staticmethod
    def _cube(scene: SceneView) -> tuple[np.ndarray, np.ndarray]:
        state = np.asarray(scene.object_state(), dtype=float)
        return state[:3].copy(), grasp_rotation(state[3:7])

    def _pregrasp(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        cube, rot = self._cube(scene)
        point = np.array([cube[0], cube[1], CUBE_REST_Z + 0.12])
        return frame.with_pose(0, tcp_from_point(point, rot, PINCH)).with_gripper(0, OPEN)

    def _grasp(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        cube, rot = self._cube(scene)
        point = np.array([cube[0], cube[1], CUBE_REST_Z - 0.005])
        return frame.with_pose(0, tcp_from_point(point, rot, PINCH))

    def _lift(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        point = point_of_tcp(frame.poses[0], PINCH) + np.array([0.0, 0.0, LIFT])
        return frame.with_pose(0, tcp_from_point(point, frame.poses[0][:3, :3], PINCH))
