"""Where the default configs are: an installed wheel's package data, or a checkout's configs/.

The wheel carries the repository's ``configs/`` tree (vehicle models, fleet, formation and fuzzy
configs, scenarios, campaigns) as the data package ``companion.default_configs`` (see
setup.py), so that ``sitl vehicle`` without ``--config`` finds its vehicle models wherever the
package is installed. In a checkout, or an editable install of one, the same files are the
``configs/`` directory beside ``companion/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def config_dir() -> Path:
    """The directory holding the default configs (``vehicles/``, ``fleet/``, ``formation/``...).

    The installed package data when there is some, else the checkout's ``configs/``.
    """
    installed = _PACKAGE_DIR / "default_configs"
    return installed if installed.is_dir() else _PACKAGE_DIR.parent / "configs"
