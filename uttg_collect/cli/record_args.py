"""``uttg-record``'s command line around draccus: the option table, ``--help``, string values, config files.

- ``--help`` is printed from the config dataclasses here (one line per option a user can set, help from the
  ``#:`` comments), without importing LeRobot or building draccus' parser.
- draccus reads every flag value as YAML, so ``--source.host ::`` became a mapping and ``--dataset.repo_id yes``
  a bool: values of string options are quoted before draccus sees them.
- A config file is read here first, so a missing file, malformed YAML or a top-level list is one line naming
  the flag and the line, not a traceback.
- LeRobot's ``TeleoperatorConfig`` (the leader's ``teleop`` field) lives in a package whose ``__init__`` imports
  torch (~3-5 s). Unless a leader is asked for, only that one small module is loaded (:func:`preload_teleop_config`).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import re
import sys
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uttg_collect.errors import ConfigError

#: help for fields that carry no ``#:`` comment in their dataclass (``sources.configs``)
FALLBACK_HELP = {
    "source.rate_hz": "input rate [Hz]",
    "source.path": ".npz recording (timestamp, action[, episode_index]) to replay",
    "source.repo_id": "LeRobot dataset whose action column is replayed",
    "source.root": "local root of --source.repo_id",
    "source.delay_ms": "constant transport delay added to every sample [ms]",
    "source.jitter_ms": "uniform arrival jitter (+-) added to every sample [ms]",
    "source.host": "address to receive on (127.0.0.1 = this machine only; 0.0.0.0 or :: = all interfaces)",
    "source.port": "UDP port to receive on (1..65535)",
    "source.secret_env": "environment variable holding the shared secret when no secret_file is given",
    "source.max_datagram": "datagrams larger than this are dropped [bytes]",
    "source.base_from_sender_xyz": "sender frame origin in the robot base frame [m], e.g. [0, 0, 0.1]",
    "source.base_from_sender_rpy": "sender frame orientation in the robot base frame (roll, pitch, yaw) [rad]",
    "source.joint_map": "list of {name, key, sign, scale, offset}: robot action name = sign*scale*reading[key]+offset",
    "source.base_from_leader_xyz": "fk mapping: leader base origin in the robot base frame [m]",
    "source.base_from_leader_rpy": "fk mapping: leader base orientation in the robot base frame [rad]",
    "source.calibrate": "run the teleoperator's calibration when connecting",
}
TELEOP_HELP = (
    "LeRobot teleoperator type (so101_leader, koch_leader, ...); its own fields follow as "
    "--source.teleop.<field>, e.g. --source.teleop.port /dev/ttyACM0 --source.teleop.id my_leader"
)
CONFIG_FLAGS = ("--config", "--config_path")


@dataclass(frozen=True)
class Option:
    flag: str  # without the leading dashes: "dataset.fps"
    kind: str  # shown in --help: "int", "float | null", "list[str]", "scripted | replay"
    default: Any
    help: str
    is_str: bool  # a plain string value: quote it before draccus reads it as YAML
    optional: bool
    group: str  # heading in --help


def _unwrap_optional(tp: Any) -> tuple[Any, bool]:
    args = typing.get_args(tp)
    if (
        args
        and type(None) in args
        and typing.get_origin(tp) in (typing.Union, getattr(__import__("types"), "UnionType"))
    ):
        rest = [a for a in args if a is not type(None)]
        return (rest[0] if len(rest) == 1 else typing.Union[tuple(rest)]), True
    return tp, False


def _type_name(tp: Any) -> str:
    if isinstance(tp, type) and not typing.get_args(tp):
        return tp.__name__
    return re.sub(r"\b[\w.]+\.(\w+)", r"\1", str(tp))


def _field_help(cls: type, name: str, flag: str) -> str:
    from draccus.wrappers.docstring import get_attribute_docstring

    doc = get_attribute_docstring(cls, name)
    for text in (doc.comment_above, doc.docstring_below, doc.comment_inline):
        text = re.sub(r"\s:\s", " ", " ".join(text.split())).lstrip(":").strip()
        if text and not text.startswith("type:") and not text.startswith("noqa"):
            return text
    return FALLBACK_HELP.get(flag, "")


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def _is_choice(tp: Any) -> bool:
    import draccus

    return isinstance(tp, type) and issubclass(tp, draccus.ChoiceRegistry)


def _walk(cls: type, prefix: str, group: str, out: list[Option]) -> None:
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        flag = prefix + f.name
        tp, optional = _unwrap_optional(hints[f.name])
        default = _default(f)
        if _is_choice(tp) and f.name == "teleop":
            out.append(Option(flag + ".type", "str", None, TELEOP_HELP, False, True, group))
        elif _is_choice(tp):
            choices = tp.get_known_choices()
            default_name = next((n for n, c in choices.items() if type(default) is c), None)
            out.append(
                Option(
                    flag + ".type",
                    " | ".join(choices),
                    default_name,
                    f"which {f.name} (the options of each type follow)",
                    False,
                    False,
                    group,
                )
            )
            for name, choice in choices.items():
                doc = " ".join((choice.__doc__ or "").replace("``", "").split()).rstrip(".")
                _walk(choice, flag + ".", f"--{flag}.type {name}" + (f" ({doc})" if doc else ""), out)
        elif isinstance(tp, type) and dataclasses.is_dataclass(tp):  # a class, not an instance: a type hint
            doc = tp.__doc__ or ""
            doc = "" if doc.startswith(tp.__name__ + "(") else " ".join(doc.replace("``", "").split()).rstrip(".")
            _walk(tp, flag + ".", group or flag + (f" ({doc})" if doc else ""), out)
        else:
            kind = _type_name(tp) + (" | null" if optional else "")
            out.append(Option(flag, kind, default, _field_help(cls, f.name, flag), tp is str, optional, group))


def options() -> list[Option]:
    """Every option of :class:`RecordConfig`, in declaration order (choices' fields after their ``type``)."""
    from uttg_collect.cli.record_config import RecordConfig

    out: list[Option] = []
    _walk(RecordConfig, "", "", out)
    return out


def _fmt_default(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    if dataclasses.is_dataclass(value):
        return ""
    return str(value)


def help_text(description: str) -> str:
    lines = [
        "usage: uttg-record [--config FILE.yaml] [--OPTION VALUE | --OPTION=VALUE ...]",
        "",
        description.replace("``", "").strip(),
        "",
        "Options (YAML keys in a --config file are the same names, nested: dataset: {fps: 30}):",
        "  -h, --help  show this help and exit",
        "  --config FILE.yaml  preset to load first (also --config_path); flags override it",
    ]
    opts = options()
    width = min(44, max(len(o.flag) + len(o.kind) + 5 for o in opts))
    groups: dict[str, list[Option]] = {}
    for opt in opts:
        groups.setdefault(opt.group, []).append(opt)
    for group, members in groups.items():
        lines.extend(["", f"{group}:" if group else "general:"])
        for opt in members:
            lines.append(_option_line(opt, width))
    lines.extend(
        [
            "",
            "Exit codes: 0 done, 2 bad configuration (one line on stderr, nothing written), "
            "1 dataset write error, 130 interrupted (SIGINT/SIGTERM; saved episodes kept).",
        ]
    )
    return "\n".join(lines) + "\n"


def _option_line(opt: Option, width: int) -> str:
    left = f"  --{opt.flag} {opt.kind}"
    default = _fmt_default(opt.default)
    text = opt.help + (f" (default: {default})" if default and not opt.flag.endswith("teleop.type") else "")
    return f"{left:<{width}} {text}" if len(left) < width else f"{left}  {text}"


def _yaml_quote(value: str) -> str:
    return "'" + value.replace("'", "''") + "'"


def quote_string_values(args: list[str]) -> list[str]:
    """Quote the values of plain-string options so that draccus' YAML reading keeps them as typed."""
    kinds: dict[str, set[tuple[bool, bool]]] = {}
    for opt in options():
        kinds.setdefault(opt.flag, set()).add((opt.is_str, opt.optional))

    def quoted(flag: str, value: str) -> str:
        seen = kinds.get(flag)
        if not seen or not all(is_str for is_str, _ in seen):
            return value
        optional = any(opt for _, opt in seen)
        if optional and value.strip().lower() in ("null", "~", "none"):
            return value
        return _yaml_quote(value)

    out, i = [], 0
    while i < len(args):
        arg = args[i]
        if arg.startswith("--") and "=" in arg:
            name, _, value = arg.partition("=")
            out.append(f"{name}={quoted(name[2:], value)}")
        elif arg.startswith("--") and i + 1 < len(args) and arg[2:] in kinds:
            out.extend([arg, quoted(arg[2:], args[i + 1])])
            i += 1
        else:
            out.append(arg)
        i += 1
    return out


def split_config_arg(argv: list[str]) -> tuple[str | None, str | None, list[str]]:
    """``(flag used, path, other args)`` for ``--config PATH`` / ``--config=PATH`` / ``--config_path ...``."""
    flag = path = None
    rest, i = [], 0
    while i < len(argv):
        arg = argv[i]
        name, eq, value = arg.partition("=")
        if name in CONFIG_FLAGS:
            flag = name
            if eq:
                path = value
            elif i + 1 < len(argv) and not argv[i + 1].startswith("--"):
                path, i = argv[i + 1], i + 1
            else:
                raise ConfigError(f"{name} needs a file path (a YAML preset such as configs/record_aloha.yaml)")
        else:
            rest.append(arg)
        i += 1
    return flag, path, rest


def source_type(args: list[str], config_text: str = "") -> str:
    """The ``--source.type`` draccus will choose: the last such flag, else the YAML's ``source.type``, else the
    default (scripted). Known before parsing, so a leader's LeRobot teleoperators can be registered first."""
    import yaml

    chosen = None
    for i, arg in enumerate(args):
        name, eq, value = arg.partition("=")
        if name == "--source.type":
            chosen = value if eq else (args[i + 1] if i + 1 < len(args) else None)
    if chosen is None and config_text:
        data = yaml.safe_load(config_text) or {}
        source = data.get("source") if isinstance(data, dict) else None
        if isinstance(source, dict) and isinstance(source.get("type"), str):
            chosen = source["type"]
    return chosen or "scripted"


def read_config_file(flag: str, path: str) -> str:
    """The file's text after checking it exists and is a YAML mapping (one-line errors otherwise)."""
    import yaml

    file = Path(path).expanduser()
    if not file.is_file():
        raise ConfigError(f"{flag} {path}: no such file")
    try:
        text = file.read_text(encoding="utf-8")
        data = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{flag} {path}: cannot read it ({err})") from err
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"{flag} {path}: not valid YAML: {problem}{where}") from err
    if data is not None and not isinstance(data, dict):
        raise ConfigError(
            f"{flag} {path}: the top level must be a mapping of options (robot: ..., dataset: ...), "
            f"got a {type(data).__name__}"
        )
    return text


def _source_owners(args: list[str]) -> dict[str, list[str]]:
    """``--source.X`` flags in ``args`` that the default (scripted) source lacks -> the types that have them."""
    from uttg_collect.sources.configs import SourceConfig

    choices = SourceConfig.get_known_choices()
    owners: dict[str, list[str]] = {}
    for arg in args:
        if not arg.startswith("--source."):
            continue
        field = arg[len("--source.") :].partition("=")[0].split(".")[0]
        if field == "type":
            return {}
        types = [n for n, c in choices.items() if field in {f.name for f in dataclasses.fields(c)}]
        if "scripted" not in types and types:
            owners[f"source.{field}"] = types
    return owners


def draccus_message(err: BaseException, args: list[str] | None = None) -> str:
    """One line from a draccus / argparse error, naming the flag (and YAML key) it is about."""
    cause: BaseException | None = err
    while cause is not None:  # a settings class's own check (__post_init__), wrapped by draccus: its message
        if isinstance(cause, ConfigError):
            message = " ".join(str(cause).split())
            flag = re.match(r"(generator|ik)\.\w+", message)
            return f"--{message}" if flag else message
        cause = cause.__cause__ or cause.__context__
    text = " ".join(str(err).split())
    if text.startswith("`") and "`:" in text:  # "`dataset.fps`: Couldn't parse 'abc' into an int"
        key, _, rest = text[1:].partition("`:")
        rest = rest.strip().replace("Could not decode the value into any of the given types: ", "")
        unknown = re.match(r"The fields `(.+)` are not valid for (\w+)", rest)
        if unknown:
            names = [n.strip() for n in unknown.group(1).split(",")]
            flags = ", ".join(f"--{key}.{n}" for n in names)
            return f"unknown option {flags} (YAML key {key}: {', '.join(names)}); see uttg-record --help"
        return f"--{key} (YAML key {key}): {rest}"
    if text.startswith("unrecognized arguments:"):
        return f"{text}; see uttg-record --help for the options"
    if text.startswith("Expected a dict with a 'type' key"):
        owners = _source_owners(args or [])
        if owners:
            return "; ".join(
                f"--{flag} is an option of --source.type {' or '.join(types)}, not of the default "
                f"scripted source: add --source.type {types[0]}"
                for flag, types in owners.items()
            )
        return f"{text}; an option of another source type? set --source.type first (see uttg-record --help)"
    if text.startswith("argument "):
        return text.replace("argument ", "", 1)
    return text


def check_npz(flag: str, path: str | Path) -> None:
    """Refuse a file that is not a NumPy ``.npz`` archive (never with numpy's advice to allow pickles)."""
    import zipfile

    import numpy as np

    file = Path(path).expanduser()
    if not file.is_file():
        raise ConfigError(f"{flag} {path}: no such file")
    try:
        with np.load(file, allow_pickle=False) as data:
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ConfigError(f"{flag} {path}: a single .npy array, expected an .npz archive of named arrays")
            data.files  # reads the archive's directory
    except ConfigError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ConfigError(f"{flag} {path}: not a readable .npz archive") from err
    except TypeError:  # np.load of a .npy returns an ndarray, which is no context manager
        raise ConfigError(f"{flag} {path}: a single .npy array, expected an .npz archive of named arrays") from None


def finite_positive(value: float | None) -> bool:
    return value is not None and math.isfinite(value) and value > 0


def preload_teleop_config() -> None:
    """Load ``lerobot.teleoperators.config`` alone, without its package (which imports torch).

    The module only needs draccus; it is registered under its own name, so when LeRobot's teleoperators are
    imported later (a leader source, a plugin) their package picks up this very module and class.
    """
    name = "lerobot.teleoperators.config"
    if name in sys.modules or "lerobot.teleoperators" in sys.modules:
        return
    spec = importlib.util.find_spec("lerobot")
    if spec is None or not spec.submodule_search_locations:
        return
    path = Path(next(iter(spec.submodule_search_locations))) / "teleoperators" / "config.py"
    module_spec = importlib.util.spec_from_file_location(name, path)
    if module_spec is None or module_spec.loader is None:
        return
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
