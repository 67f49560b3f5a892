"""The I/O edge: MAVLink endpoints, the signed field bus, the vehicle link, geodetic frames.

Modules: ``dialect`` (hybridswarm.xml + generated module), ``mavlink`` (protocol object and
counters), ``transport`` (endpoints), ``signing``, ``fieldbus``, ``peers``, ``geo``, ``vehicle``,
``sdnotify``. The pure cores never import this package.
"""
