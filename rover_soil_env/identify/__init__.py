"""Pressure-sinkage parameters from plate-sinkage tests, with bootstrap uncertainty.

A plate test is a loading curve: force ``F`` [N] on a rigid circular plate of diameter ``d``
[m] against its sinkage ``z`` [m]. Three pressure-sinkage models are fitted jointly over all
tests, ``F = A p(z)`` with the plate area ``A = pi d^2 / 4`` [m^2]:

* ``"bekker"``: ``p = (k_c / b + k_phi) z^n`` (Bekker), ``k_c`` [N/m^(n+1)], ``k_phi`` [N/m^(n+2)];
* ``"reece"``: ``p = (k1 + k2 b) (z / b)^n`` (Reece; the paper's Eq. 1), ``k1`` [Pa], ``k2`` [N/m^3];
* ``"size-power"``: ``p = (k / d^m) z^n`` (Meirion-Griffith and Spenko, J. Terramechanics 48,
  2011, "A modified pressure-sinkage model for small, rigid wheels on deformable terrains"),
  ``k`` [N/m^(n+2-m)], ``m`` dimensionless, ``d`` the plate diameter.

**Which length is b.** Bekker's ``b`` is the smaller dimension of the loaded area; for a
circular plate the usual convention (Bekker's) is its **radius**, ``b = d / 2``. That is the
default (``plate_length="radius"``); ``"diameter"`` is available to compare with data reduced
the other way (it doubles a Bekker ``k_c`` and leaves ``k_phi`` unchanged). The size-power
model is written in the diameter whatever the convention.

**A wheel from a plate fit.** The wheel's ``b`` is its width (Eq. 1). Bekker and Reece fits
convert to :class:`~rover_soil_env.soil.SoilParameters` at that width. The size-power model is
evaluated at the plate that the same convention equates with the wheel: the circular plate whose
``b`` is the wheel width, ``d = 2 b`` with the radius convention (``d = b`` with the diameter
convention); pass ``plate_diameter=`` to :meth:`ModelFit.to_reece` to choose another length
(Meirion-Griffith and Spenko use the wheel diameter for wheels).

**Weights.** Weighted least squares on force (``scipy.optimize.least_squares``). Residual of
point ``i`` of test ``j``: ``sqrt(dz_i / Z_j) (F_model - F_i) / max(|F_i|, f_floor max_j F)``,
with ``dz_i`` the trapezoid share of the point in sinkage and ``Z_j`` the sinkage span of the
test. So the error is *relative* (small and large forces count alike; the floor, default 5 % of
the test's largest force, keeps the near-zero first points from dominating), every test carries
the same total weight whatever its number of rows, and the sinkage range counts uniformly
(densely sampled stretches do not dominate).

**First-contact offset.** By default (``offset="fit"``) each test ``j`` gets its own sinkage
offset ``z0_j``, bounded to ``|z0_j| <= offset_bound`` (default 3 mm), fitted jointly with the
soil: ``z_eff = z - z0_j``, and the force is 0 where ``z_eff <= 0``. The default is to estimate
it because the zero of measured sinkage is uncertain by about a millimetre (soft first contact,
late starts) and a fixed error in the zero biases ``n``. ``offset="none"`` fixes ``z0_j = 0``.

**Uncertainty.** Bootstrap over whole tests (points within a test are not independent),
stratified by diameter (each resample draws, with replacement, as many tests of each diameter as
there are), refitting everything; percentile intervals. With three tests per diameter the
bootstrap has few distinct resamples and tends to make intervals narrow; treat them as a lower
bound of the uncertainty. The band of a fitted curve is the pointwise percentile band of the
bootstrap curves (a confidence band of the mean curve, not the spread of single tests).

**Model choice.** Leave-one-diameter-out cross-validation: fit on all other diameters, predict
the tests of the held-out one (their own offsets are fitted with the soil held fixed: the offset
is a property of a test's zeroing, not of the soil), and report the weighted RMS and the mean of
the relative force error.

**One diameter.** The size dependence is then not identifiable: only ``n`` and one modulus,
``p = k_phi z^n`` (model ``"size-independent"``, Bekker's form with ``k_c = 0``), are fitted.

Units are SI throughout. Only numpy and scipy are needed; matplotlib is imported by
:func:`plot_fits` and :func:`plot_wheel_prediction` only.

**Modules** (each imports only those above it; this package re-exports their public names):

* :mod:`~rover_soil_env.identify.plates`: plate tests, reading and checking CSV files;
* :mod:`~rover_soil_env.identify.models`: the pressure-sinkage models and their parameters;
* :mod:`~rover_soil_env.identify.synthetic`: plate tests from a known model;
* :mod:`~rover_soil_env.identify.fit`: the weighted least-squares fit (:func:`fit_model`);
* :mod:`~rover_soil_env.identify.uncertainty`: the bootstrap and the cross-validation;
* :mod:`~rover_soil_env.identify.wheel`: the clamped-wheel prediction;
* :mod:`~rover_soil_env.identify.pipeline`: the whole identification (:func:`identify`);
* :mod:`~rover_soil_env.identify.soil_files`: JSON and YAML soil files;
* :mod:`~rover_soil_env.identify.plots`: the figures;
* :mod:`~rover_soil_env.identify.report`: ``fit.json``, ``report.md`` and the other outputs;
* :mod:`~rover_soil_env.identify.cli`: the command line ``rover-soil identify`` (also
  ``python -m rover_soil_env.identify``); not imported by this package.
"""

from __future__ import annotations

# the types and limits are importable from here too (as before the package), not in __all__
from .fit import DEFAULT_BINS as DEFAULT_BINS
from .fit import N_BOUNDS as N_BOUNDS
from .fit import Z_REF as Z_REF
from .fit import ModelFit, fit_model
from .fit import OffsetMode as OffsetMode
from .models import MODELS, PARAMETERS, model_modulus, model_pressure
from .models import Model as Model
from .models import PlateLength as PlateLength
from .pipeline import Identification, identify
from .plates import MIN_POINTS as MIN_POINTS
from .plates import PLATE_CSV_MAX_BYTES as PLATE_CSV_MAX_BYTES
from .plates import PLATE_DIAMETER_RANGE as PLATE_DIAMETER_RANGE
from .plates import PLATE_SINKAGE_MAX as PLATE_SINKAGE_MAX
from .plates import FloatArray as FloatArray
from .plates import PlateDataError, PlateTest, check_tests, parse_diameter, read_plate_csv, read_plate_tests
from .plots import LEGEND_FONTSIZE as LEGEND_FONTSIZE
from .plots import plot_fits, plot_wheel_prediction
from .report import report_markdown, write_outputs
from .soil_files import soil_file_values, write_soil_file
from .synthetic import synthetic_plate_tests
from .uncertainty import Bootstrap, CrossValidation, bootstrap, cross_validate
from .wheel import WHEEL_SIZE_RANGE as WHEEL_SIZE_RANGE
from .wheel import WheelPrediction, check_wheel_size, predict_wheel

__all__ = [
    "MODELS",
    "PARAMETERS",
    "PlateDataError",
    "PlateTest",
    "parse_diameter",
    "read_plate_csv",
    "read_plate_tests",
    "check_tests",
    "check_wheel_size",
    "ModelFit",
    "Bootstrap",
    "CrossValidation",
    "WheelPrediction",
    "fit_model",
    "bootstrap",
    "cross_validate",
    "predict_wheel",
    "model_modulus",
    "model_pressure",
    "synthetic_plate_tests",
    "write_soil_file",
    "soil_file_values",
    "Identification",
    "identify",
    "write_outputs",
    "report_markdown",
    "plot_fits",
    "plot_wheel_prediction",
]
