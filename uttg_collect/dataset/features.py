"""The LeRobot feature schema of a recording: measured joints, commanded joints, one video per camera.

Names follow the robot's action vector (ALOHA: gym-aloha's 14 names, as in the ``lerobot/aloha_sim_*``
datasets), so a policy trained on the recording sees the same layout as on those datasets.
"""

from __future__ import annotations

from collections.abc import Sequence

STATE = "observation.state"
ACTION = "action"
IMAGE_PREFIX = "observation.images."


def image_key(camera: str) -> str:
    if "/" in camera or not camera:
        raise ValueError(f"camera name {camera!r} cannot be a dataset key (no '/', not empty)")
    return IMAGE_PREFIX + camera


def build_features(
    action_names: Sequence[str], cameras: Sequence[str], height: int, width: int, video: bool = True
) -> dict[str, dict]:
    """``LeRobotDataset.create`` features: ``observation.state``, ``action`` (float32) and the cameras."""
    names = list(action_names)
    features: dict[str, dict] = {
        STATE: {"dtype": "float32", "shape": (len(names),), "names": names},
        ACTION: {"dtype": "float32", "shape": (len(names),), "names": names},
    }
    for camera in cameras:
        features[image_key(camera)] = {
            "dtype": "video" if video else "image",
            "shape": (int(height), int(width), 3),
            "names": ["height", "width", "channels"],
        }
    return features
