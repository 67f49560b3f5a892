"""The project's MAVLink dialect: ``hybridswarm.xml`` (common.xml plus FORMATION) and the
pymavlink module generated from it, ``hybridswarm.py`` (committed; see :mod:`.generate`)."""
