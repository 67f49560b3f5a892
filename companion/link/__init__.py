"""The I/O edge: MAVLink endpoints, the signed field bus, the vehicle link, geodetic frames.

Modules: ``dialect`` (hybridswarm.xml + generated module), ``mavlink`` (protocol object and
counters), ``codec`` (its encoder and fast decoder), ``transport`` (endpoints), ``reconnect``
(when a failed vehicle link is reopened), ``signing``, ``fieldbus``, ``peers``, ``geo``,
``vehicle``. The pure cores never import this package.
"""
