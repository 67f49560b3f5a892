"""The companion daemons: thin shells that run a node (``companion.nodes``) on the wall clock.

``companion ugv --config FILE`` is :func:`companion.daemons.ugv.main`, ``companion uav --config
FILE`` is :func:`companion.daemons.uav.main`; both use :mod:`companion.daemons.shell` for what
they share (config, links, sd_notify, the loop, logs, signals): the fixed-rate loop and the stop
signals are :mod:`companion.daemons.loop`, the JSON-line logs :mod:`companion.daemons.logs`,
systemd's notify protocol :mod:`companion.daemons.sdnotify`, the link-health events
:mod:`companion.daemons.health`. Each daemon module adds only the node it builds and its
safe-exit sequence.
"""
