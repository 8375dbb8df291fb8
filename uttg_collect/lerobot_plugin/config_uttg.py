"""``--teleop.type=uttg``: any input source smoothed and up-converted by UTTG, as a LeRobot teleoperator.

The inner source is ``uttg-record``'s ``--source`` choice, one level down:

    --teleop.source.type=leader --teleop.source.teleop.type=so101_leader --teleop.source.teleop.port=/dev/ttyACM0
    --teleop.source.type=scripted                       # virtual operator; needs a uttg sim robot
    --teleop.source.type=replay --teleop.source.repo_id=local/demo --teleop.source.root=DIR
    --teleop.source.type=pose_stream --teleop.source.port=5005
    --teleop.source.type=webxr                          # phone / headset page, URL printed at connect

``--teleop.generator.mode`` / ``.predict`` / ``.method`` / ``.rate_out`` / ``.watchdog_s`` are ``uttg-record``'s
``--generator.*`` (the same :class:`~uttg_collect.settings.GeneratorSettings`); ``--teleop.ik.posture_weight``
is its ``--ik.posture_weight``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.teleoperators.config import TeleoperatorConfig

from uttg_collect.lerobot_plugin.inner_choices import TeleopSourceChoice
from uttg_collect.settings import GeneratorSettings
from uttg_collect.settings.ik import IKSettings
from uttg_collect.sources.configs import ScriptedSourceConfig


@TeleoperatorConfig.register_subclass("uttg")
@dataclass(kw_only=True)
class UttgConfig(TeleoperatorConfig):
    #: the operator input: leader | scripted | replay | pose_stream | webxr (fields as uttg-record's --source.*);
    #: a ``SourceConfig`` (the annotation is the choice view that keeps draccus from nesting uttg in uttg)
    source: TeleopSourceChoice = field(default_factory=ScriptedSourceConfig)  # type: ignore[assignment]
    #: the trajectory generator: mode, predict, method, rate_out, watchdog_s (as uttg-record's --generator.*)
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    #: id of the uttg sim robot to link to (its --robot.id); unset matches a sim robot without id
    sim_robot_id: str | None = None
    #: kinematic model for limits/IK: aloha, franka or a parameter file (uttg-config generate);
    #: default: the linked sim robot's. Required with real robots.
    robot_model: str | None = None
    #: action key suffix for robots that are not uttg sim robots (LeRobot's convention: "<joint>.pos")
    action_suffix: str = ".pos"
    #: the robot's action units: si (rad, m, gripper 0..1; uttg sim robots) or degrees (LeRobot arms with
    #: use_degrees=true: joints in degrees, gripper 0..100); an inner leader is converted the same way
    units: str = "si"
    #: auto (sim with a uttg sim robot and scripted/replay input, wall otherwise) | sim | wall
    clock: str = "auto"
    #: get_action() waits this long for the first input when the robot's position is unknown [s]
    first_input_timeout_s: float = 5.0
    #: pose inputs: PlaCo IK settings
    ik: IKSettings = field(default_factory=IKSettings)
