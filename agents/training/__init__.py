"""Training: zoo-format configs and their schema, the project config, run folders, policy loading, train, tune.

Imports :mod:`agents.control` only (besides the shared base modules of :mod:`agents`).
"""
