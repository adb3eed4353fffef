"""Execution: one plan's work on workers (:mod:`.workers`), many plans at once (:mod:`.many`).

This package imports nothing eagerly: :mod:`.workers` serves the planner, :mod:`.many` calls it.
"""
