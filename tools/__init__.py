"""Maintenance tools of the repository, outside the wheel (not installed with the package).

* :mod:`tools.readme`: regenerates every deterministic table of the README and checks it for
  drift (``python -m tools.readme [--write]``, from the repository's root). It lives here, not in
  ``rover_soil_env``, because two of its tables run the application (``agents``): the library
  imports nothing of the application.
"""
