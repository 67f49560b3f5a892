"""Problems that a schema's own checks find, each naming the field it concerns.

A cross-field check (``min < neutral < max``, ``eps < kappa``) runs inside pydantic's validation
of one model, so it can only name fields relative to that model; :class:`FieldProblems` carries
those relative locations out of pydantic, and :func:`companion.config.api.translate` prefixes
them with the model's own place in the document and looks up their lines.
"""

from __future__ import annotations

from companion.config.loader import Loc

__all__ = ["FieldProblems", "problems_from"]


class FieldProblems(ValueError):
    """One or more problems, each naming a field relative to the model that raises it.

    ``FieldProblems((("min",), "must be < neutral"))``. ``near`` optionally names a field whose
    line to report when the named field is absent from the file (e.g. ``role`` for a section
    that the role requires).
    """

    def __init__(self, *problems: tuple[Loc, str], near: Loc | None = None) -> None:
        self.problems: tuple[tuple[Loc, str], ...] = tuple(problems)
        self.near = near
        super().__init__("; ".join(f"{'.'.join(map(str, loc))}: {msg}" for loc, msg in problems))


def problems_from(checks: list[tuple[Loc, str]], near: Loc | None = None) -> None:
    """Raise :class:`FieldProblems` for ``checks`` if it is not empty."""
    if checks:
        raise FieldProblems(*checks, near=near)
