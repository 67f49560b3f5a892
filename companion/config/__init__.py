"""YAML config files into typed, validated, frozen objects.

Every problem is a :class:`ConfigError` naming the file, the line and the field; all problems of
a file are raised together as :class:`ConfigErrors`. ``load_config(path)`` dispatches on the
document's ``kind:`` (see :func:`register_kind`); ``load_as(path, Model)`` validates against a
given model. ``companion check`` is :func:`companion.config.check.main`.
"""

from companion.config.api import (
    Loaded,
    get_kind,
    known_kinds,
    load,
    load_as,
    load_config,
    register_kind,
    validate_document,
)
from companion.config.errors import ConfigError, ConfigErrors
from companion.config.formation import FormationConfig
from companion.config.loader import Document, load_document
from companion.config.uav import UavConfig
from companion.config.ugv import UgvConfig

__all__ = [
    "ConfigError",
    "ConfigErrors",
    "Document",
    "FormationConfig",
    "Loaded",
    "UavConfig",
    "UgvConfig",
    "get_kind",
    "known_kinds",
    "load",
    "load_as",
    "load_config",
    "load_document",
    "register_kind",
    "validate_document",
]
