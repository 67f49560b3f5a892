"""The performance suite of issue 8: ``python -m benchmarks`` (``make bench``).

Every number is measured in the run, next to the baseline a user would otherwise pick, measured in
the same run. The table is printed and written to ``benchmarks/results.json``; docs/performance.md
explains the rows. Not part of the test run (tests/benchmarks only checks that it imports and that
one quick row runs).

Groups (``--only NAME``): ``field``, ``fuzzy``, ``companions``, ``latency``, ``simulator``,
``fieldbus``. ``--quick`` runs fewer repetitions and shorter simulations (the rows say so).
"""
