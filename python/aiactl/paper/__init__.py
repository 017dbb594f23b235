"""The paper's reproduction: its numbers once (:mod:`~aiactl.paper.numbers`), the verdicts on
its claims (:mod:`~aiactl.paper.verdicts`), Table 3's PSO tunings (:mod:`~aiactl.paper.table3`)
and the whole run, ``aiactl reproduce`` (:mod:`~aiactl.paper.reproduce`).

The subpackage's ``__init__`` imports nothing, so that :mod:`aiactl.report` may use the
verdict tables without importing the reproduction (which imports the report).
"""
