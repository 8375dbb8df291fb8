"""What the argparse CLIs (``uttg-evaluate``, ``uttg-replay``, ``uttg-config``) share: one-line errors, exit 2."""

from __future__ import annotations

import argparse
import math
import sys

from uttg_collect.errors import ConfigError


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr (no usage block), exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: {' '.join(message.split())} (see {self.prog} --help)\n")


def rate(text: str) -> float:
    """An argparse type: a finite rate > 0 [Hz]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a rate in Hz (a number > 0), got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a rate in Hz > 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def dry_run_method(spec: str, limits, rate_in: float, rate_out: float, groups, q0) -> None:
    """Build method ``spec`` and let it plan twice, so a parameter out of range (``mu=7``) raises here.

    Some parameters are only checked when the first plan is made; raises ``UnknownMethodError`` naming the spec.
    """
    import numpy as np

    from uttg_collect.methods import UnknownMethodError, make_follower

    try:
        follower = make_follower(spec, limits, rate_in, rate_out, groups)
        q = limits.clip_position(np.asarray(q0, dtype=float))[0]
        follower.reset(0.0, q)
        for k in range(3):
            follower.push(k / rate_in, q)
            follower.state(k / rate_in + 0.5 / rate_out)
    except (UnknownMethodError, ValueError, ArithmeticError) as err:
        raise UnknownMethodError(f"method {spec!r}: {' '.join(str(err).split())}") from None


def fail(prog: str, err: BaseException | str) -> int:
    """Print ``prog: message`` as one line on stderr; returns exit code 2."""
    print(f"{prog}: {' '.join(str(err).split())}", file=sys.stderr)
    return 2


__all__ = ["ConfigError", "OneLineParser", "fail", "non_negative", "rate"]
