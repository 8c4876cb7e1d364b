"""Evaluation: every controller on one scenario set, the oracle's labels, scores, tables, figures, OOD.

Imports :mod:`agents.control` and :mod:`agents.training`, never :mod:`agents.studies`.
"""
