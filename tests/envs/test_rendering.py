"""Cameras: image shapes, renderer reuse, clean GL shutdown, and a clear error without an OpenGL backend."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest

from uttg_collect.envs.aloha import CAMERAS as ALOHA_CAMERAS
from uttg_collect.envs.aloha import AlohaEnv
from uttg_collect.envs.errors import UnknownCameraError
from uttg_collect.envs.franka import CAMERAS as FRANKA_CAMERAS
from uttg_collect.envs.franka import FrankaEnv
from uttg_collect.envs.rendering import CameraRig, RenderConfig


def _run_python(code: str, **env_vars: str) -> subprocess.CompletedProcess:
    env = {**os.environ, **env_vars}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120, env=env
    )


def test_aloha_cameras_have_the_requested_shape():
    with AlohaEnv(cameras=ALOHA_CAMERAS, render=RenderConfig(width=160, height=120)) as env:
        obs = env.reset(seed=0)
        assert set(obs.images) == set(ALOHA_CAMERAS)
        for image in obs.images.values():
            assert image.shape == (120, 160, 3) and image.dtype == np.uint8
        top = obs.images["top"]
        assert top.std() > 5  # not a blank frame
        # the cube is red and visible from the top camera
        red = (top[..., 0] > 150) & (top[..., 1] < 80) & (top[..., 2] < 80)
        assert red.sum() > 3


def test_franka_cameras_and_framebuffer_growth():
    with FrankaEnv(cameras=FRANKA_CAMERAS, render=RenderConfig(width=800, height=600)) as env:
        images = env.reset(seed=0).images
        assert {name: im.shape for name, im in images.items()} == {n: (600, 800, 3) for n in FRANKA_CAMERAS}


def test_renderers_are_reused_and_effects_off_by_default():
    with AlohaEnv(cameras=["top"], render=RenderConfig(width=64, height=48)) as env:
        env.reset(seed=0)
        renderer = env._rig._renderers["top"]
        assert renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] == 0
        assert renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] == 0
        assert env.model.vis.quality.offsamples == 0
        first = env.render()["top"]
        env.advance_to(0.1)
        assert env._rig._renderers["top"] is renderer
        assert env.render()["top"].shape == first.shape


def test_effects_can_be_turned_on():
    model = AlohaEnv().model
    assert model.vis.quality.offsamples == 4  # the MJCF's anti-aliasing, off by default when rendering
    config = RenderConfig(width=32, height=24, shadows=True, reflections=True, multisamples=4)
    with CameraRig(model, ["top"], config) as rig:
        flags = rig._renderers["top"].scene.flags
        assert flags[mujoco.mjtRndFlag.mjRND_SHADOW] == 1 and flags[mujoco.mjtRndFlag.mjRND_REFLECTION] == 1
        assert model.vis.quality.offsamples == 4
        assert rig.render(mujoco.MjData(model))["top"].shape == (24, 32, 3)


def test_geom_groups_select_what_is_drawn():
    with FrankaEnv(cameras=["front"], render=RenderConfig(width=64, height=48, geom_groups=(0, 1, 3))) as env:
        low_poly = env.reset(seed=0).images["front"]
    with FrankaEnv(cameras=["front"], render=RenderConfig(width=64, height=48)) as env:
        visual = env.reset(seed=0).images["front"]
    assert low_poly.shape == visual.shape and not np.array_equal(low_poly, visual)
    with pytest.raises(ValueError, match="geom groups"):
        RenderConfig(geom_groups=(9,))


def test_unknown_camera_is_named():
    with pytest.raises(UnknownCameraError, match="front_left"):
        AlohaEnv(cameras=["front_left"])


def test_env_without_cameras_renders_nothing(aloha):
    assert aloha.reset(seed=0).images == {} and aloha.render() == {}


def test_close_is_idempotent_and_physics_still_steps():
    env = AlohaEnv(cameras=["top"], render=RenderConfig(width=32, height=24))
    env.reset(seed=0)
    env.close()
    env.close()
    env.advance_to(0.02)
    assert env.observe().images == {}


@pytest.mark.parametrize("close", [True, False], ids=["closed", "left-open"])
def test_interpreter_exit_prints_no_gl_errors(close):
    result = _run_python(
        f"""
        from uttg_collect.envs.aloha import AlohaEnv
        from uttg_collect.envs.rendering import RenderConfig
        env = AlohaEnv(cameras=["top", "left_wrist"], render=RenderConfig(width=64, height=48))
        env.reset(seed=0)
        for _ in range(3):
            env.advance(0.02)
            assert env.render()["top"].shape == (48, 64, 3)
        if {close}:
            env.close()
        print("ok")
        """
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
    assert "EGL" not in result.stderr and "Exception ignored" not in result.stderr, result.stderr


def test_missing_gl_backend_raises_a_clear_error():
    result = _run_python(
        """
        from uttg_collect.envs.aloha import AlohaEnv
        from uttg_collect.envs.errors import RenderingUnavailableError
        env = AlohaEnv()                      # physics works without GL
        env.reset(seed=0)
        env.advance(0.02)
        try:
            AlohaEnv(cameras=["top"])
        except RenderingUnavailableError as err:
            print("raised:", err)
        """,
        MUJOCO_GL="disable",
    )
    assert result.returncode == 0, result.stderr
    assert "raised:" in result.stdout and "MUJOCO_GL=disable" in result.stdout and "libegl1" in result.stdout


def test_headless_backend_is_selected_when_unset():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run(
        [sys.executable, "-c", "import os, uttg_collect.envs as e; print(os.environ['MUJOCO_GL'], e.GL_BACKEND)"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert result.returncode == 0, result.stderr
    backend = result.stdout.split()
    assert backend[0] == backend[1] and backend[0] in ("egl", "osmesa", "disable")
