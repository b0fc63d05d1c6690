"""Bad input from the user, and how the command lines report it.

:class:`UserError` marks an error whose cause is the input, not the code: a path that does not exist, a
directory that is not a bag, a bag without the scenario's topics, a checkpoint that is corrupt or whose
views differ from the data's, an unknown config preset. The ``f2c`` entry points (f2c_core.cli,
f2c_ros.cli, f2c-play, f2c-record, ``python -m f2c_core.train``) catch it in one place,
:func:`run_command`, and turn it into ONE line on stderr, ``<prog>: error: <message>``, and exit
status 2 (argparse's convention for bad usage); no traceback. Set ``F2C_TRACEBACK=1`` to get the
traceback anyway. Every other exception is a bug and keeps its traceback.

The error classes of the project that stand for bad input derive from it (and from ValueError, which
their callers catch): :class:`f2c_core.views.ViewSpecError`, :class:`f2c_core.checkpoint.CheckpointError`,
:class:`DataError`, :class:`ConfigError`, :class:`f2c_ros.bags.bag_dataset.BagDatasetError`,
:class:`f2c_ros.scenario.ScenarioError`.
"""
from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any


class UserError(Exception):
    """Bad input to a command; the message names the problem (and the file or option at fault)."""


class DataError(UserError, ValueError):
    """A trajectory file that is missing or cannot be read."""


class ConfigError(UserError, ValueError):
    """A training config, preset or ``--set`` override that does not exist or does not parse."""


def one_line(err: BaseException) -> str:
    """The message of ``err`` on one line (its lines joined with '; ')."""
    text = str(err) or type(err).__name__
    return "; ".join(part.strip() for part in text.splitlines() if part.strip())


def require_paths(option: str, paths: Iterable[str | Path | None]) -> None:
    """Fail with ``<option> <path>: no such file or directory`` for the first path that does not exist."""
    for p in paths:
        if p is not None and not Path(p).exists():
            raise UserError(f"{option} {p}: no such file or directory")


def exit_with_error(parser: argparse.ArgumentParser, message: str) -> None:
    """Print ``<prog>: error: <message>`` as one line on stderr and exit with status 2."""
    parser.exit(2, f"{parser.prog}: error: {message}\n")


def run_command(parser: argparse.ArgumentParser, fn: Callable[..., Any], *args: Any) -> int:
    """``fn(*args)`` -> its exit status; a :class:`UserError` becomes one stderr line and exit status 2."""
    try:
        return int(fn(*args) or 0)
    except UserError as err:
        if os.environ.get("F2C_TRACEBACK"):
            raise
        exit_with_error(parser, one_line(err))
        raise  # not reached: parser.exit raises SystemExit
