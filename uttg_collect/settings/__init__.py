"""Typed settings shared by every entry point (``uttg-record``, the LeRobot ``uttg`` teleoperator, the rig):
what picks and configures the generator, and which clock runs it. Resolved here, once."""

from uttg_collect.settings.clock import CLOCKS, ClockChoiceError, choose_clock
from uttg_collect.settings.generator import GeneratorSettings, GeneratorSettingsError

__all__ = ["CLOCKS", "ClockChoiceError", "GeneratorSettings", "GeneratorSettingsError", "choose_clock"]
