"""Configuration errors that name the file, the line and the field.

Every problem found in a config file becomes one :class:`ConfigError`. A loader collects all
problems of a file and raises them together as :class:`ConfigErrors`, which is itself a
``ConfigError`` (the first problem), so ``except ConfigError`` catches both.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path


def display_path(path: str | os.PathLike[str]) -> str:
    """Return ``path`` relative to the working directory when it lies below it, else absolute."""
    p = Path(path)
    try:
        absolute = p.resolve()
    except OSError:
        return str(p)
    try:
        return str(absolute.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(absolute)


class ConfigError(ValueError):
    """One problem in one config file.

    ``file`` is the file's path, ``line`` its 1-based line (``None`` when the problem concerns the
    whole file, e.g. file not found), ``field`` the dotted path of the field (``""`` when none
    applies, e.g. a YAML syntax error) and ``message`` what is wrong. ``str()`` gives
    ``"configs/fleet/ugv-2.yaml:12: formation.dr_in: must be > 0 (got -3)"``.
    """

    def __init__(
        self, file: str | os.PathLike[str], line: int | None, field: str, message: str
    ) -> None:
        self.file = Path(file)
        self.line = line
        self.field = field
        self.message = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = display_path(self.file)
        if self.line is not None:
            where = f"{where}:{self.line}"
        if self.field:
            return f"{where}: {self.field}: {self.message}"
        return f"{where}: {self.message}"

    def __str__(self) -> str:
        return self._format()

    def __repr__(self) -> str:
        return f"ConfigError({str(self.file)!r}, {self.line!r}, {self.field!r}, {self.message!r})"

    def sort_key(self) -> tuple[str, int, str, str]:
        """Order errors by file, then line, then field, then message."""
        return (str(self.file), self.line or 0, self.field, self.message)


class ConfigErrors(ConfigError):
    """All problems found while loading a config: a ``ConfigError`` standing for the first one.

    ``errors`` holds every problem, ordered by file and line; ``str()`` lists one per line.
    """

    def __init__(self, errors: Iterable[ConfigError]) -> None:
        unique: dict[str, ConfigError] = {}
        for error in errors:
            for single in error.errors if isinstance(error, ConfigErrors) else (error,):
                unique.setdefault(str(single), single)
        ordered = sorted(unique.values(), key=ConfigError.sort_key)
        if not ordered:
            raise ValueError("ConfigErrors needs at least one error")
        self.errors: tuple[ConfigError, ...] = tuple(ordered)
        first = ordered[0]
        super().__init__(first.file, first.line, first.field, first.message)

    def __str__(self) -> str:
        return "\n".join(str(error) for error in self.errors)

    def __repr__(self) -> str:
        return f"ConfigErrors({list(self.errors)!r})"
