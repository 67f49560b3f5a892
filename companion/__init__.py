"""Companion-computer software for hybrid UAV/UGV swarm formations.

Pure cores (formation, fuzzy, uav, ugv) know nothing of sockets; ``companion.link`` is the I/O
edge. See ``docs/architecture.md``.
"""
