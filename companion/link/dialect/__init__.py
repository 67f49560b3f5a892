"""The project's MAVLink dialect: ``hybridswarm.xml`` (common.xml plus FORMATION) and the
pymavlink module generated from it, ``hybridswarm.py`` (committed; see :mod:`.generate`).

:data:`DIALECT_VERSION` counts the wire forms of the dialect's own messages: it goes up with
every change that makes an older build unable to decode them (a field added, retyped or renamed:
the names are part of a message's CRC extra), so a fleet is known to need one build throughout.
"""

#: 1: FORMATION with vx, vy (CRC extra 58); 2: its velocity named v_east, v_north (CRC extra 234)
DIALECT_VERSION = 2
