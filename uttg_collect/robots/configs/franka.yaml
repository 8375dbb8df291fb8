# Franka Emika Panda + Franka Hand. URDF from the example-robot-data wheel (panda_description).
# Limits: position/velocity from the URDF (= Franka's published q_min/q_max, dq_max); acceleration and jerk are
# Franka's published FCI limits ('franka-fci': ddq_max, dddq_max from frankaemika.github.io/docs/control_parameters.html,
# the same numbers as libfranka's rate_limiting.h). Cartesian FCI limits (1.7 m/s, 13 m/s^2, 6500 m/s^3) are not used.
# Action (8): joint1..joint7 (panda_joint1..7), gripper normalized 0 closed .. 1 open <-> each finger 0 .. 0.04 m.
# TCP: 0.1034 m along panda_hand z, between the fingertips (= the URDF's panda_hand_tcp frame).
# Home: [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4], gripper open.
name: franka
description: Franka Emika Panda with the Franka Hand (example-robot-data URDF); 7 arm joints + normalized gripper

# URDF file: relative to this file, absolute, or package://NAME/... (ROS_PACKAGE_PATH, cmeel wheels,
# Python packages are searched).
urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf

# Frame in which pose targets (4x4) are expressed.
base_frame: panda_link0

# Scale factors applied to every velocity / acceleration / jerk limit
# (UTTG's maxVelFactor / maxAccFactor / maxJerkFactor).
max_vel_factor: 1.0
max_acc_factor: 1.0
max_jerk_factor: 1.0

# Every movable URDF joint, in URDF order (checked on load). lower/upper/velocity come from the URDF
# (SI: rad, m, rad/s, m/s; you may tighten them, never widen). URDFs have no acceleration/jerk limits:
# each value says where it comes from ('default: ...' = uttg-config's placeholder, replace it with the
# vendor's value when known).
joints:
- name: panda_joint1
  type: revolute
  lower: -2.8973
  upper: 2.8973
  velocity: 2.175
  acceleration: {value: 15.0, source: 'franka-fci: ddq_max'}
  jerk: {value: 7500.0, source: 'franka-fci: dddq_max'}
- name: panda_joint2
  type: revolute
  lower: -1.7628
  upper: 1.7628
  velocity: 2.175
  acceleration: {value: 7.5, source: 'franka-fci: ddq_max'}
  jerk: {value: 3750.0, source: 'franka-fci: dddq_max'}
- name: panda_joint3
  type: revolute
  lower: -2.8973
  upper: 2.8973
  velocity: 2.175
  acceleration: {value: 10.0, source: 'franka-fci: ddq_max'}
  jerk: {value: 5000.0, source: 'franka-fci: dddq_max'}
- name: panda_joint4
  type: revolute
  lower: -3.0718
  upper: -0.0698
  velocity: 2.175
  acceleration: {value: 12.5, source: 'franka-fci: ddq_max'}
  jerk: {value: 6250.0, source: 'franka-fci: dddq_max'}
- name: panda_joint5
  type: revolute
  lower: -2.8973
  upper: 2.8973
  velocity: 2.61
  acceleration: {value: 15.0, source: 'franka-fci: ddq_max'}
  jerk: {value: 7500.0, source: 'franka-fci: dddq_max'}
- name: panda_joint6
  type: revolute
  lower: -0.0175
  upper: 3.7525
  velocity: 2.61
  acceleration: {value: 20.0, source: 'franka-fci: ddq_max'}
  jerk: {value: 10000.0, source: 'franka-fci: dddq_max'}
- name: panda_joint7
  type: revolute
  lower: -2.8973
  upper: 2.8973
  velocity: 2.61
  acceleration: {value: 20.0, source: 'franka-fci: ddq_max'}
  jerk: {value: 10000.0, source: 'franka-fci: dddq_max'}
- name: panda_finger_joint1
  type: prismatic
  lower: 0.0
  upper: 0.04
  velocity: 0.2
  acceleration: {value: 2.0, source: 'project-chosen: gripper limit x stroke 0.04 m'}
  jerk: {value: 40.0, source: 'project-chosen: gripper limit x stroke 0.04 m'}
- name: panda_finger_joint2
  type: prismatic
  lower: 0.0
  upper: 0.04
  velocity: 0.2
  acceleration: {value: 2.0, source: 'project-chosen: gripper limit x stroke 0.04 m'}
  jerk: {value: 40.0, source: 'project-chosen: gripper limit x stroke 0.04 m'}

# Each gripper is one normalized action value g (0 closed .. 1 open):
# joint k = closed[k] + g * (open[k] - closed[k]).
# Its limits are in normalized units (1/s, 1/s^2, 1/s^3).
grippers:
- name: gripper
  joints: [panda_finger_joint1, panda_finger_joint2]
  closed: [0.0, 0.0]
  open: [0.04, 0.04]
  velocity: {value: 5.0, source: 'urdf: finger velocity 0.2 m/s / stroke 0.04 m'}
  acceleration: {value: 50.0, source: project-chosen}
  jerk: {value: 1000.0, source: project-chosen}

# The action vector, in order: an arm joint (URDF name) or a gripper.
action:
- {name: joint1, joint: panda_joint1}
- {name: joint2, joint: panda_joint2}
- {name: joint3, joint: panda_joint3}
- {name: joint4, joint: panda_joint4}
- {name: joint5, joint: panda_joint5}
- {name: joint6, joint: panda_joint6}
- {name: joint7, joint: panda_joint7}
- {name: gripper, gripper: gripper}

# IK targets: a URDF frame plus a TCP offset (xyz in m, rpy in rad) in that frame.
end_effectors:
- name: hand
  frame: panda_hand
  tcp: {xyz: [0.0, 0.0, 0.1034], rpy: [0.0, 0.0, 0.0]}

# Home configuration, per action name (grippers normalized).
home:
  joint1: 0.0
  joint2: -0.785398
  joint3: 0.0
  joint4: -2.356194
  joint5: 0.0
  joint6: 1.570796
  joint7: 0.785398
  gripper: 1.0

# What uttg-record, the LeRobot sim robot, uttg-replay and uttg-evaluate use unless told otherwise.
defaults:
  env: franka_pick_cube         # simulated env (omit for a robot without a simulation)
  fps: 30                       # dataset frames per second
  cameras: [front, wrist]       # observation.images.<camera>
  width: 320                    # camera image size [px]
  height: 240
  episode_time_s: 15.0          # episode length cap [s]
  task: Pick up the red cube and lift it.
