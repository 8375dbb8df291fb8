"""``--robot.type=uttg_servo``: UTTG in front of any LeRobot robot, with its own servo process.

The device class is re-exported here, where LeRobot's factory looks for ``UttgServo`` (the config's parent
package). Importing this package loads no MuJoCo and starts nothing.
"""

from uttg_collect.lerobot_plugin.servo.config_uttg_servo import UttgServoConfig
from uttg_collect.lerobot_plugin.servo.uttg_servo import ServoStoppedError, UttgServo

__all__ = ["ServoStoppedError", "UttgServo", "UttgServoConfig"]
