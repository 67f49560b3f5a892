"""What the ``companion`` and ``sitl`` commands do around a subcommand.

``--version`` prints the installed version (:mod:`companion.version`). A config problem that a
subcommand lets through still ends as its ``file:line: field: problem`` lines on stderr and
exit 2, as ``companion check`` gives, never as a traceback. ``companion.config`` is not
imported here (it takes a quarter of a second, and ``--help`` stays fast): an error of its
kind can only have been raised once it was imported.
"""

from __future__ import annotations

import sys

from companion.dispatch import dispatch
from companion.version import print_version

#: exit status of a command stopped by an invalid config (as ``companion check`` gives)
EXIT_CONFIG = 2


def _is_config_error(exc: BaseException) -> bool:
    errors = sys.modules.get("companion.config.errors")
    return errors is not None and isinstance(exc, errors.ConfigError)


def run(prog: str, description: str, subcommands: dict[str, tuple[str, str]],
        argv: list[str]) -> int:
    """Dispatch ``argv`` to a subcommand (:func:`companion.dispatch.dispatch`) or print the
    version; return the exit status."""
    if argv[:1] == ["--version"]:
        return print_version(prog)
    try:
        return dispatch(prog, f"{description.rstrip('.')}; --version: the installed version.",
                        subcommands, argv)
    except ValueError as exc:
        if not _is_config_error(exc):
            raise
        print(exc, file=sys.stderr)
        return EXIT_CONFIG
