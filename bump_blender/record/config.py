"""``~/.config/bump/bumprc.toml`` (the report's §5.1 ``.bumprc`` wish): :func:`config_path`,
:func:`load_config` and the keys of its ``[render]`` and ``[record]`` sections."""

from __future__ import annotations

import os
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..core.reading import FileReadError, read_utf8
from .codec import parse_bytes
from .device import RESUME_CHOICES
from .errors import ConfigError
from .values import MAX_BAUD, MAX_RETRIES, bad_count, bad_seconds

__all__ = ["CONFIG_ENV", "RECORD_KEYS", "RENDER_KEYS", "config_path", "load_config"]

CONFIG_ENV = "BUMP_CONFIG"
CONFIG_MAX_BYTES = 1 << 20  # a bigger bumprc is not one

# The keys bumprc.toml may hold, with their TOML types.  Every key is optional; the command
# line overrides them.  [render] is read by the renderer (cli/render.py), [record] here.
RENDER_KEYS: dict[str, tuple[type, ...]] = {
    "engine": (str,),  # "eevee", "cycles" or "workbench"              (--engine)
    "resolution": (str,),  # "WxH", e.g. "1920x1080"                    (--resolution)
    "samples": (int,),  # render samples                                (--samples)
    "fps": (int, float),  # frames per second of the video              (--fps)
    "format": (str,),  # "png" or "exr"                                 (--format)
    "overwrite": (bool,),  # re-render frames whose files exist         (--overwrite)
    "allow_exec": (bool,),  # let mexecute run shell commands           (--allow-exec)
}
RECORD_KEYS: dict[str, tuple[type, ...]] = {
    "url": (str,),  # the recorder's port or pyserial URL; unset: no recording (--record)
    "baud": (int,),  # 9600                                             (--record-baud)
    "send": (str,),  # record command with escapes, "'\\n"             (--record-send)
    "ack": (str,),  # acknowledgement with escapes; "" or unset: sleep `wait` (--record-ack)
    "wait": (int, float),  # seconds to wait when there is no ack, 6  (--record-wait)
    "timeout": (int, float),  # seconds per attempt, 30               (--record-timeout)
    "retries": (int,),  # re-sends after a timeout, 0                 (--record-retries)
    "resume": (str,),  # a frame sent, never confirmed: "resend" or "skip" (--record-resume)
}
_CHOICES = {("render", "engine"): ("eevee", "cycles", "workbench"),
            ("render", "format"): ("png", "exr"), ("record", "resume"): RESUME_CHOICES}


def config_path() -> Path:
    """Where the bumprc lives: ``$BUMP_CONFIG``, else ``$XDG_CONFIG_HOME/bump/bumprc.toml``
    (``~/.config/bump/bumprc.toml`` when XDG_CONFIG_HOME is unset)."""
    override = os.environ.get(CONFIG_ENV)
    if override:
        return Path(override).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join("~", ".config")
    return Path(base).expanduser() / "bump" / "bumprc.toml"


def load_config(path: str | os.PathLike[str] | None = None) -> dict[str, dict[str, Any]]:
    """Read the bumprc (see :func:`config_path`) into ``{"render": {...}, "record": {...}}``.

    Example ``~/.config/bump/bumprc.toml``::

        [render]
        engine = "cycles"
        resolution = "1280x720"
        samples = 64

        [record]
        url = "/dev/ttyUSB0"
        send = "'\\n"       # the VAS-IV command (TOML needs the backslash doubled)
        ack = "OK\\r\\n"    # wait for this answer instead of sleeping `wait` seconds
        timeout = 20
        retries = 1

    Only keys present are returned: callers keep their own defaults for the rest.  ``send``
    and ``ack`` come back as bytes (escapes resolved by :func:`parse_bytes`; an empty ``ack``
    as None).  A missing file gives empty sections; a file that is not valid TOML, or an
    unknown section, key, type or value, raises ConfigError naming the file.
    """
    where = Path(path).expanduser() if path is not None else config_path()
    result: dict[str, dict[str, Any]] = {"render": {}, "record": {}}
    try:
        data = tomllib.loads(read_utf8(where, CONFIG_MAX_BYTES, "a bumprc's size"))
    except (FileNotFoundError, NotADirectoryError):
        if path is not None or os.environ.get(CONFIG_ENV):
            # a file the user named explicitly should exist
            raise ConfigError(f"{where}: no such config file") from None
        return result
    except FileReadError as exc:  # a folder, a FIFO, a device, not UTF-8, over the cap
        raise ConfigError(str(exc)) from None
    except RecursionError:
        raise ConfigError(f"{where}: nested too deep") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    except ValueError as exc:  # tomllib's own int() of a 5,000-digit number, say
        raise ConfigError(f"{where}: {str(exc)[:120]}") from None
    schemas = {"render": RENDER_KEYS, "record": RECORD_KEYS}
    for section, table in data.items():
        if section not in schemas:
            raise ConfigError(f"{where}: unknown section [{section}] "
                              f"(known: {', '.join(f'[{s}]' for s in schemas)})")
        if not isinstance(table, dict):
            raise ConfigError(f"{where}: {section} must be a [{section}] table")
        for key, value in table.items():
            result[section][key] = _config_value(where, section, key, value, schemas[section])
    return result


def _config_value(where: Path, section: str, key: str, value: Any,
                  schema: Mapping[str, tuple[type[Any], ...]]) -> Any:
    if key not in schema:
        raise ConfigError(f"{where}: unknown key {key!r} in [{section}] "
                          f"(known: {', '.join(schema)})")
    types = schema[key]
    # bool is an int in Python, but `retries = true` is a mistake, not 1
    if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
        wanted = {(str,): "a string", (int,): "an integer", (bool,): "true or false",
                  (int, float): "a number"}[types]
        raise ConfigError(f"{where}: [{section}] {key} must be {wanted}, not {value!r}")
    choices = _CHOICES.get((section, key))
    if choices and value not in choices:
        raise ConfigError(f"{where}: [{section}] {key} must be one of {', '.join(choices)}, "
                          f"not {value!r}")
    if section == "render" and key == "resolution" and not re.fullmatch(r"\d+x\d+", value):
        raise ConfigError(f"{where}: [render] resolution must look like 1920x1080, "
                          f"not {value!r}")
    if section == "render" and key in ("samples", "fps") and value <= 0:
        raise ConfigError(f"{where}: [render] {key} must be positive, not {value!r}")
    if section == "record":
        if key in ("send", "ack"):
            try:
                value = parse_bytes(value)
            except ValueError as exc:
                raise ConfigError(f"{where}: [record] {key}: {exc}") from exc
            if key == "ack" and not value:
                value = None
            if key == "send" and not value:
                raise ConfigError(f"{where}: [record] send must not be empty")
        problem = _bad_record_number(key, value)
        if problem:
            raise ConfigError(f"{where}: [record] {key} {problem}")
    return value


def _bad_record_number(key: str, value: Any) -> str | None:
    if key in ("wait", "timeout"):
        return bad_seconds(value, zero=key == "wait")
    if key == "baud":
        return bad_count(value, 1, MAX_BAUD)
    if key == "retries":
        return bad_count(value, 0, MAX_RETRIES)
    return None
