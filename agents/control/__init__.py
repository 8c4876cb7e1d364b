"""Acting on the env: the controllers, the oracle, the one episode runner, scenario sets, suspensions.

The lowest room of the application: it imports nothing from :mod:`agents.training`,
:mod:`agents.evaluation` or :mod:`agents.studies`.
"""
