"""ALOHA transfer cube, as an operator would do it: the right arm picks the cube and brings it to mid-air, the
left arm takes it there, the right lets go and backs off, the left holds it.

Geometry (world frame = the robot base frame of the ``aloha`` robot config; arms at x = -/+0.47 m, y = 0.5 m):

- The IK's TCP is the fingertip point, 0.15 m along ``gripper_link`` x (gym-aloha's calibration site); the
  fingers are ~12 cm long, so every goal below places the cube centre at a *grasp point* some cm behind the
  tips and converts it to a TCP.
- The fingers close along the tool y axis. The right arm grasps the cube's ±y faces, tool x tilted 60° down
  toward the cube; at the hand-over it points at the left arm. The left arm approaches along +x with its tool
  rolled 90° (fingers vertical), so its fingers close on the cube's top and bottom faces, clear of the right's.
- Closed loop: the left arm's goals are computed from where the cube actually is when each phase starts.
"""

from __future__ import annotations

import numpy as np

from uttg_collect.sources.base import SceneView
from uttg_collect.sources.scripted.motion import (
    Keyframe,
    Phase,
    frame_from_axes,
    point_of_tcp,
    rot_z,
    tcp_from_point,
)
from uttg_collect.sources.scripted.operator import Script

LEFT, RIGHT = 0, 1  # end effector and gripper order of the aloha robot config
#: where the cube centre sits in each TCP (fingertip) frame: the right arm pinches it near the fingertips so
#: that, tilted 60°, the tips stay above the table; the left one takes it deeper, 5 cm behind its tips
RIGHT_GRASP = np.array([-0.025, 0.0, 0.0])
LEFT_GRASP = np.array([-0.05, 0.0, 0.0])
GRASP = {LEFT: LEFT_GRASP, RIGHT: RIGHT_GRASP}
OPEN, CLOSED = 1.0, 0.0
#: cube centre on the table (4 cm cube) and the hand-over point of the grasp centre
CUBE_REST_Z = 0.02
MEET = np.array([0.02, 0.5, 0.25])
TILT = np.radians(60.0)
RIGHT_BASE = np.array([0.469, 0.5])
#: right arm: grasp orientation (tool x down toward the cube; turned about z so it stays in the arm's
#: vertical plane, see _pick_rotation) and hand-over orientation (tool x toward -x)
RIGHT_PICK = frame_from_axes([-np.cos(TILT), 0.0, -np.sin(TILT)], [0.0, -1.0, 0.0], np.zeros(3))[:3, :3]
RIGHT_MEET = frame_from_axes([-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], np.zeros(3))[:3, :3]
#: left arm: approach along +x, fingers vertical
LEFT_TAKE = frame_from_axes([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.zeros(3))[:3, :3]


def _pick_rotation(cube: np.ndarray) -> np.ndarray:
    """RIGHT_PICK turned to the azimuth from the right arm's base to the cube.

    An orientation outside the arm's vertical plane needs forearm roll; reached through the wrist
    singularity (wrist angle 0) it makes differential IK spin forearm roll and wrist rotate by ~pi.
    """
    d = cube[:2] - RIGHT_BASE
    return rot_z(float(np.arctan2(d[1], d[0]) - np.pi)) @ RIGHT_PICK


def _hold(scene: SceneView, frame: Keyframe) -> Keyframe:
    return frame


def _cube(scene: SceneView) -> np.ndarray:
    return np.asarray(scene.object_state(), dtype=float)[:3].copy()


def _place(frame: Keyframe, arm: int, point: np.ndarray, rot: np.ndarray) -> Keyframe:
    return frame.with_pose(arm, tcp_from_point(point, rot, GRASP[arm]))


class AlohaTransferScript(Script):
    env_names = ("aloha_transfer_cube",)
    num_end_effectors = 2
    num_grippers = 2

    def phases(self) -> list[Phase]:
        # Like a person watching the robot: where precision matters, wait until the arm has arrived or the
        # grip has closed before the next move (the arm follows the stream with the method's lag).
        return [
            Phase("right: open, above the cube", 1.3, self._right_pregrasp, wait="pose"),
            Phase("right: down to the cube", 0.9, self._right_grasp, wait="pose"),
            Phase("right: close", 0.5, lambda s, f: f.with_gripper(RIGHT, CLOSED), wait="grip"),
            Phase("right: bring the cube to mid-air", 1.5, self._right_meet, wait="pose"),
            Phase("settle", 0.2, _hold),
            Phase("left: open, in front of the cube", 1.2, self._left_pregrasp, wait="pose"),
            Phase("left: onto the cube", 0.7, self._left_grasp, wait="pose"),
            Phase("left: close", 0.5, lambda s, f: f.with_gripper(LEFT, CLOSED), wait="grip"),
            Phase("right: open", 0.4, lambda s, f: f.with_gripper(RIGHT, OPEN), wait="grip"),
            Phase("right: back off", 0.7, self._right_retreat),
            Phase("left: hold", 0.6, _hold),
        ]

    # ---- right arm ---------------------------------------------------------------------------------
    @staticmethod
    def _right_target(scene: SceneView) -> np.ndarray:
        cube = _cube(scene)
        cube[2] = CUBE_REST_Z + 0.004
        return cube

    def _right_pregrasp(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        target = self._right_target(scene)
        rot = _pick_rotation(target)
        point = target - 0.08 * rot[:, 0]  # back off along the approach axis
        return _place(frame, RIGHT, point, rot).with_gripper(RIGHT, OPEN)

    def _right_grasp(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        target = self._right_target(scene)
        return _place(frame, RIGHT, target, _pick_rotation(target))

    def _right_meet(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        return _place(frame, RIGHT, MEET, RIGHT_MEET)

    def _right_retreat(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        point = point_of_tcp(frame.poses[RIGHT], RIGHT_GRASP) + np.array([0.07, 0.0, 0.0])
        return _place(frame, RIGHT, point, RIGHT_MEET)

    # ---- left arm -----------------------------------------------------------------------------------
    @staticmethod
    def _held_cube(scene: SceneView) -> np.ndarray:
        cube = _cube(scene)
        return cube if cube[2] > 0.1 else MEET.copy()  # dropped: aim where it should have been

    def _left_pregrasp(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        point = self._held_cube(scene) + np.array([-0.12, 0.0, 0.0])
        return _place(frame, LEFT, point, LEFT_TAKE).with_gripper(LEFT, OPEN)

    def _left_grasp(self, scene: SceneView, frame: Keyframe) -> Keyframe:
        point = self._held_cube(scene) + np.array([-0.008, 0.0, 0.0])
        return _place(frame, LEFT, point, LEFT_TAKE)
