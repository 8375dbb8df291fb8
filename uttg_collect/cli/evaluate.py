"""``uttg-evaluate``: offline benchmarks (``stream``, ``success``, ``dataset``).

Each sub-command lives in its own module exposing ``add_parser(subparsers)``; the module is imported only
when listed here, and heavy imports (MuJoCo, LeRobot) happen inside the sub-command's ``run``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

SUBCOMMANDS = {
    "stream": "uttg_collect.cli.evaluate_stream",
    "success": "uttg_collect.cli.evaluate_success",
    "dataset": "uttg_collect.cli.evaluate_dataset",
}


def build_parser() -> argparse.ArgumentParser:
    from uttg_collect.cli.common import OneLineParser

    parser = OneLineParser(prog="uttg-evaluate", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module_name in SUBCOMMANDS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            if err.name != module_name:
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done, 2 bad input (one line on stderr, nothing written); ``dataset`` also 1 (see there)."""
    from uttg_collect.cli.common import fail
    from uttg_collect.errors import ConfigError

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ConfigError as err:
        return fail(f"uttg-evaluate {args.command}", err)


if __name__ == "__main__":
    sys.exit(main())
