"""Companion nodes: one vehicle's core wired to its vehicle link and the field bus.

A node is what both the daemon shell (wall clock, real sockets) and the lockstep world (simulated
clock, in-memory links carrying real MAVLink bytes) run: ``node.step(now)`` polls its links, steps
its pure core and sends the results. Nodes never open sockets themselves: the caller hands them
endpoints (``companion.link.transport``).
"""
