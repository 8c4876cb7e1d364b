"""Maintenance tools of the repository, outside the wheel (not installed with the package).

* :mod:`tools.docs_tables`: regenerates every deterministic table of the README and the docs
  pages (``docs/*.md``) and checks them for drift (``python -m tools.docs_tables [--write]``,
  from the repository's root). It lives here, not in ``rover_soil_env``, because some of its
  tables run the application (``agents``): the library imports nothing of the application.
"""
