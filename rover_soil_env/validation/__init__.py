"""Validation tools, apart from the physics: they are not needed to simulate or to train.

* :mod:`.reference`: an independent event-driven solution with ``scipy.integrate.solve_ivp``
  (DOP853), the accuracy reference of the tests and benchmarks;
* :mod:`.report`: the physics accuracy tables (``python -m rover_soil_env.validation.report``);
* :mod:`.figures`: the paper's figures (``rover-soil-figures``; needs the ``plot`` extra).

The docs' table generator, which also runs the application, is ``tools/docs_tables.py`` in the
repository (``python -m tools.docs_tables [--write]``), outside the package.
"""
