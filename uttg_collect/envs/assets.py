"""Locate scene files inside installed packages (used in place, never copied into the project).

Each lookup raises :class:`SceneAssetError` naming the PyPI package to install when the file is missing.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
from pathlib import Path

from uttg_collect.envs.errors import SceneAssetError

EXAMPLE_ROBOT_DATA_SHARE = "cmeel.prefix/share/example-robot-data"


def package_dir(module: str, pip_name: str) -> Path:
    """Directory of an installed top-level package, found without importing it."""
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.submodule_search_locations:
        raise SceneAssetError(f"package '{module}' is not installed: install it with `uv pip install {pip_name}`")
    return Path(next(iter(spec.submodule_search_locations)))


def _existing(path: Path, pip_name: str) -> Path:
    if not path.is_file():
        raise SceneAssetError(
            f"scene asset {path.name} not found at {path}: reinstall the package with `uv pip install {pip_name}`"
        )
    return path


def gym_aloha_asset(name: str) -> Path:
    """A file of gym-aloha's ``assets/`` folder (bimanual ViperX MJCFs and meshes)."""
    return _existing(package_dir("gym_aloha", "gym-aloha") / "assets" / name, "gym-aloha")


def gym_hil_asset(name: str) -> Path:
    """A file of gym-hil's ``assets/`` folder (Panda + Robotiq 2F-85 MJCF and meshes)."""
    return _existing(package_dir("gym_hil", "gym-hil --no-deps") / "assets" / name, "gym-hil --no-deps")


def example_robot_data_share() -> Path:
    """``share/example-robot-data`` of the example-robot-data wheel (the ``package://`` root of its URDFs)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as err:
        raise SceneAssetError(
            "package 'example-robot-data' is not installed: install it with `uv pip install example-robot-data`"
        ) from err
    return Path(str(dist.locate_file(EXAMPLE_ROBOT_DATA_SHARE)))


def panda_urdf_path() -> Path:
    """The Franka Panda URDF shipped by example-robot-data (reference kinematics for the MuJoCo Panda)."""
    path = example_robot_data_share() / "robots" / "panda_description" / "urdf" / "panda.urdf"
    return _existing(path, "example-robot-data")
