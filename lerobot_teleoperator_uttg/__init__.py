"""Discovery shim for LeRobot's plugin scan.

LeRobot's CLIs import every installed distribution whose name starts with ``lerobot_teleoperator_`` (and the
other ``lerobot_*_`` prefixes) as a module of the same name. This project's distribution is named
``lerobot_teleoperator_uttg``, so this module is what gets imported; importing the real plugin registers
``--teleop.type=uttg``, ``--robot.type=uttg_sim_aloha|uttg_sim_franka|uttg_servo`` and the ``uttg_mujoco`` camera.
"""

import uttg_collect.lerobot_plugin  # noqa: F401  (registers the LeRobot config choices)
