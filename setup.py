"""setuptools build script: the one part of the packaging that pyproject.toml cannot state.

The wheel carries the repository's ``configs/`` tree (vehicle models, fleet, formation and fuzzy
configs, scenarios, campaigns) as the data package ``companion.default_configs``, so that
``sitl vehicle`` without ``--config`` finds its vehicle models outside a checkout
(:mod:`companion.config.defaults`). pyproject.toml's ``packages.find`` cannot add a package that
lives in another directory, so the package list is made here: every package under
``companion/`` and ``sitl/`` (what that ``find`` listed) plus the data package, mapped to
``configs/``. Which files each package carries is pyproject.toml's ``package-data``.
"""

from setuptools import find_namespace_packages, setup

DATA_PACKAGE = "companion.default_configs"
DATA_DIR = "configs"

#: the data package and its subdirectories (listed, or setuptools warns about each of them)
data_packages = [DATA_PACKAGE] + [
    f"{DATA_PACKAGE}.{name}" for name in find_namespace_packages(where=DATA_DIR)
]

setup(
    packages=[*find_namespace_packages(include=["companion*", "sitl*"]), *data_packages],
    package_dir={DATA_PACKAGE: DATA_DIR},
)
