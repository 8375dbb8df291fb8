"""``--teleop.type=uttg``: any input source smoothed and up-converted by UTTG, as a LeRobot teleoperator.

The inner source is ``uttg-record``'s ``--source`` choice, one level down:

    --teleop.source.type=leader --teleop.source.teleop.type=so101_leader --teleop.source.teleop.port=/dev/ttyACM0
    --teleop.source.type=scripted                       # virtual operator; needs a uttg sim robot
    --teleop.source.type=replay --teleop.source.repo_id=local/demo --teleop.source.root=DIR
    --teleop.source.type=pose_stream --teleop.source.port=5005

``--teleop.mode`` / ``--teleop.predict`` / ``--teleop.method`` pick the trajectory generator exactly as in
``uttg-record``; ``--teleop.rate_out`` is the generator's output (servo) rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.teleoperators.config import TeleoperatorConfig

from uttg_collect.lerobot_plugin.inner_choices import TeleopSourceChoice
from uttg_collect.sources.configs import ScriptedSourceConfig


@TeleoperatorConfig.register_subclass("uttg")
@dataclass(kw_only=True)
class UttgConfig(TeleoperatorConfig):
    #: the operator input: leader | scripted | replay | pose_stream (fields as uttg-record's --source.*);
    #: a ``SourceConfig`` (the annotation is the choice view that keeps draccus from nesting uttg in uttg)
    source: TeleopSourceChoice = field(default_factory=ScriptedSourceConfig)  # type: ignore[assignment]
    #: smooth | fast | precise | rapid (uttg-smooth, uttg-fast, uttg-precise+kf, uttg-rapid+kf)
    mode: str = "smooth"
    #: Kalman predictor on (the +kf variants) or off
    predict: bool = True
    #: any uttg_collect.methods spec (zoh, linear, ruckig, uttg-rapid:mu=0.3, ...); overrides mode/predict
    method: str | None = None
    #: trajectory generator output (servo) rate [Hz]
    rate_out: float = 200.0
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
    #: no input for this long: the command comes to rest until input resumes [s]
    watchdog_s: float = 0.5
    #: get_action() waits this long for the first input when the robot's position is unknown [s]
    first_input_timeout_s: float = 5.0
    #: PlaCo posture weight for pose inputs (None = PlaCo IK's own default)
    ik_posture_weight: float | None = 1e-4
