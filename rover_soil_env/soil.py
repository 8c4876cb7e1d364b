"""Soil parameters in the Reece pressure-sinkage form used by the reference paper.

The paper writes the pressure under a plate (or a wheel rim) at sinkage ``z`` as
Eq. (1)::

    sigma = (k1 + k2 * b) * (z / b) ** n          [Pa]

with ``b`` the plate/wheel width [m], ``k1`` [Pa], ``k2`` [N/m^3] and ``n`` dimensionless.
Bekker's form is ``sigma = (k_c / b + k_phi) * z ** n`` with ``k_c`` [N/m^(n+1)] and
``k_phi`` [N/m^(n+2)]. Both give the same pressure at width ``b`` when::

    k1 = k_c * b ** (n - 1),     k2 = k_phi * b ** (n - 1)

so a Bekker-form soil maps to a Reece-form soil *at one width*; :func:`from_bekker` takes that
width explicitly and :meth:`SoilParameters.to_bekker` inverts it.

Negative ``k_c`` / ``k1``. Cohesionless sands often show the inverse size effect (larger plates
sink less at the same pressure), which a Bekker fit expresses as ``k_c < 0``. What must hold is a
positive modulus at the width in use, ``k_c / b + k_phi > 0`` or ``k1 + k2 b > 0``; it is checked
where a width is known (:meth:`SoilParameters.check_width`, called by :meth:`~SoilParameters.modulus`,
:func:`from_bekker`, :meth:`~SoilParameters.to_bekker`, :func:`soil_preset`, the simulator and
the env). :class:`SoilParameters`, :func:`from_bekker`, :meth:`SoilParameters.from_dict` and
:func:`load_soil` accept a negative ``k_c``/``k1`` when ``k_phi``/``k2 > 0``.

Magnitudes: ``|k1|`` and ``k2`` are bounded by :data:`MODULUS_MAX` (four orders beyond the
stiffest published soils), which keeps every force of the clamped-wheel law finite.

Angles: ``phi`` is stored in **radians** (SI); :meth:`SoilParameters.phi_deg` and the
``phi_deg=`` argument of the constructors that read published tables take degrees.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from .checks import check_finite, check_range

#: Largest accepted ``|k1|`` [Pa] and ``k2`` [N/m^3].
MODULUS_MAX = 1e12

__all__ = [
    "SoilParameters",
    "BekkerSoil",
    "SOIL_PRESETS",
    "from_bekker",
    "soil_preset",
    "preset_names",
    "MEASURED_PRESETS",
    "MODULUS_MAX",
    "load_soil",
]


@dataclass(frozen=True)
class SoilParameters:
    """Soil in the Reece form of the paper's Eq. (1), plus shear and stress-location terms.

    Attributes:
        n: Sinkage exponent, dimensionless, in (0, 2].
        k1: Cohesive pressure-sinkage modulus [Pa], ``|k1| <= MODULUS_MAX``; negative (larger
            plates sink less) only with ``k2 > 0``, and then the modulus ``k1 + k2 b`` is positive
            only for ``b > -k1 / k2``, which :meth:`check_width` verifies wherever a width is used.
        k2: Frictional pressure-sinkage modulus [N/m^3], >= 0; ``k1`` and ``k2`` not both 0;
            > 0 when ``k1 < 0``.
        c: Cohesion [Pa], >= 0.
        phi: Internal friction angle [rad], in [0, pi/2).
        K: Janosi-Hanamoto shear deformation modulus [m], > 0.
        c1: Wong-Reece coefficient of Eq. (4), theta_m = (c1 + c2 * i) * theta_1, in [0, 1].
        c2: Wong-Reece slip coefficient of Eq. (4), in [0, 1]; ``c1 + c2 <= 1`` so that the
            peak stress stays inside the contact patch at every slip in [0, 1].
        name: Optional label (a preset name, for example).

    The default ``c1 = 0.43`` and ``c2 = 0.32`` are Wong and Reece's (J. Terramechanics 4(1),
    1967) values as transcribed in public wheel-soil codes (not checked against the 1967 paper);
    the reference paper gives no values. They only matter for the driven
    wheel, not for the vertical (clamped-wheel) dynamics.
    """

    n: float
    k1: float
    k2: float
    c: float = 0.0
    phi: float = math.radians(30.0)
    K: float = 0.01
    c1: float = 0.43
    c2: float = 0.32
    name: str = ""

    def __post_init__(self) -> None:
        n = check_range("n", self.n, 0.0, 2.0, low_open=True)
        k1 = check_range("k1", self.k1, -MODULUS_MAX, MODULUS_MAX, unit="Pa")
        if k1 < 0.0:
            try:
                k2 = check_range("k2", self.k2, 0.0, MODULUS_MAX, low_open=True, unit="N/m^3")
            except ValueError as exc:
                raise ValueError(f"{exc}: a negative k1 (larger plates sink less) needs k2 > 0") from None
        else:
            k2 = check_range("k2", self.k2, 0.0, MODULUS_MAX, unit="N/m^3")
        if k1 == 0.0 and k2 == 0.0:
            raise ValueError("k1 [Pa] and k2 [N/m^3] must not both be zero (the soil would carry no load)")
        c = check_range("c", self.c, 0.0, math.inf, high_open=True, unit="Pa")
        phi = check_range("phi", self.phi, 0.0, math.pi / 2, high_open=True, unit="rad")
        K = check_range("K", self.K, 0.0, math.inf, low_open=True, high_open=True, unit="m")
        c1 = check_range("c1", self.c1, 0.0, 1.0)
        c2 = check_range("c2", self.c2, 0.0, 1.0)
        if c1 + c2 > 1.0 + 1e-12:
            raise ValueError(f"c1 + c2 must be <= 1 (theta_m <= theta_1 at slip 1), got {c1 + c2!r}")
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {self.name!r}")
        for field, value in (
            ("n", n),
            ("k1", k1),
            ("k2", k2),
            ("c", c),
            ("phi", phi),
            ("K", K),
            ("c1", c1),
            ("c2", c2),
        ):
            object.__setattr__(self, field, value)

    @property
    def phi_deg(self) -> float:
        """Internal friction angle [deg]."""
        return math.degrees(self.phi)

    def modulus(self, width: float) -> float:
        """Combined modulus ``k1 + k2 * b`` [Pa] of Eq. (1) at wheel width ``b`` [m].

        Raises:
            ValueError: the modulus is not positive at this width (only possible with ``k1 < 0``).
        """
        return self.check_width(width)

    def check_width(self, width: float) -> float:
        """Check that the modulus ``k1 + k2 b`` is positive at width ``b`` [m]; returns it [Pa].

        Raises:
            ValueError: naming the width and the modulus when ``k1 + k2 b <= 0``.
        """
        width = check_range("width", width, 0.0, math.inf, low_open=True, high_open=True, unit="m")
        modulus = self.k1 + self.k2 * width
        if not modulus > 0.0:
            label = f"soil {self.name!r}" if self.name else "soil"
            raise ValueError(
                f"{label} has no bearing modulus at width b = {width:g} m: k1 + k2 b = {self.k1:g} Pa + "
                f"{self.k2:g} N/m^3 * {width:g} m = {modulus:g} Pa <= 0 (a negative k1 needs b > "
                f"-k1/k2 = {-self.k1 / self.k2 if self.k2 > 0 else math.inf:g} m)"
            )
        return modulus

    def to_bekker(self, width: float) -> BekkerSoil:
        """Bekker-form moduli that give the same pressure at width ``width`` [m]."""
        width = check_range("width", width, 0.0, math.inf, low_open=True, high_open=True, unit="m")
        self.check_width(width)
        scale = width ** (1.0 - self.n)
        return BekkerSoil(
            n=self.n,
            k_c=self.k1 * scale,
            k_phi=self.k2 * scale,
            c=self.c,
            phi_deg=self.phi_deg,
            K=self.K,
            name=self.name,
        )

    def with_(self, **changes: Any) -> SoilParameters:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict of the fields (``phi`` in radians)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SoilParameters:
        """Build from a dict with the field names; ``phi_deg`` may replace ``phi``.

        A negative ``k1`` is accepted with ``k2 > 0``; the modulus is checked where the width is
        known.

        Raises:
            ValueError: unknown keys, missing ``n``/``k1``/``k2``, or out-of-range values.
        """
        if not isinstance(values, dict):
            raise ValueError(f"soil must be given as a dict, got {type(values).__name__}")
        values = dict(values)
        if "phi_deg" in values:
            if "phi" in values:
                raise ValueError("give either phi [rad] or phi_deg [deg], not both")
            values["phi"] = math.radians(check_finite("phi_deg", values.pop("phi_deg")))
        allowed = {"n", "k1", "k2", "c", "phi", "K", "c1", "c2", "name"}
        unknown = sorted(set(values) - allowed)
        if unknown:
            raise ValueError(f"unknown soil field(s) {unknown}; allowed: {sorted(allowed | {'phi_deg'})}")
        missing = [key for key in ("n", "k1", "k2") if key not in values]
        if missing:
            raise ValueError(f"soil dict is missing required field(s) {missing}")
        return cls(**values)


@dataclass(frozen=True)
class BekkerSoil:
    """A soil as published in Bekker's form ``sigma = (k_c / b + k_phi) z^n``.

    Attributes:
        n: Sinkage exponent, dimensionless.
        k_c: Cohesive modulus [N/m^(n+1)].
        k_phi: Frictional modulus [N/m^(n+2)].
        c: Cohesion [Pa].
        phi_deg: Internal friction angle [deg] (tables publish degrees).
        K: Shear deformation modulus [m].
        name: Label.
        source: Where the numbers come from.
    """

    n: float
    k_c: float
    k_phi: float
    c: float
    phi_deg: float
    K: float
    name: str = ""
    source: str = ""

    def to_reece(self, width: float, **extra: Any) -> SoilParameters:
        """Reece-form :class:`SoilParameters` equal to this soil at wheel width ``width`` [m]."""
        return from_bekker(
            n=self.n,
            k_c=self.k_c,
            k_phi=self.k_phi,
            width=width,
            c=self.c,
            phi_deg=self.phi_deg,
            K=self.K,
            name=self.name,
            **extra,
        )


def from_bekker(
    *,
    n: float,
    k_c: float,
    k_phi: float,
    width: float,
    c: float = 0.0,
    phi_deg: float = 30.0,
    K: float = 0.01,
    **extra: Any,
) -> SoilParameters:
    """Reece-form soil equivalent to Bekker moduli at wheel width ``width`` [m].

    ``k1 = k_c * b**(n-1)`` [Pa], ``k2 = k_phi * b**(n-1)`` [N/m^3], so that
    ``(k_c/b + k_phi) z^n == (k1 + k2 b) (z/b)^n`` for every ``z`` at ``b = width``.

    A negative ``k_c`` (the inverse size effect of many sands) is accepted when ``k_phi > 0``
    and the modulus ``k_c / b + k_phi`` is positive at ``b = width``.

    Raises:
        ValueError: out-of-range values, or a modulus ``<= 0`` at this width (naming both).
    """
    n = check_range("n", n, 0.0, 2.0, low_open=True)
    width = check_range("width", width, 0.0, math.inf, low_open=True, high_open=True, unit="m")
    if check_finite("k_c", k_c) < 0.0:
        k_c = check_finite("k_c", k_c)
        k_phi = check_range("k_phi", k_phi, 0.0, math.inf, low_open=True, high_open=True, unit="N/m^(n+2)")
        if not k_c / width + k_phi > 0.0:
            raise ValueError(
                f"Bekker soil has no bearing modulus at width b = {width:g} m: k_c / b + k_phi = "
                f"{k_c:g} / {width:g} + {k_phi:g} = {k_c / width + k_phi:g} N/m^(n+2) <= 0"
            )
    else:
        k_c = check_range("k_c", k_c, 0.0, math.inf, high_open=True, unit="N/m^(n+1)")
        k_phi = check_range("k_phi", k_phi, 0.0, math.inf, high_open=True, unit="N/m^(n+2)")
    scale = width ** (n - 1.0)
    phi = math.radians(check_finite("phi_deg", phi_deg))
    soil = SoilParameters(n=n, k1=k_c * scale, k2=k_phi * scale, c=c, phi=phi, K=K, **extra)
    soil.check_width(width)
    return soil


# Published Bekker-form values. Units: k_c N/m^(n+1), k_phi N/m^(n+2), c Pa, phi deg, K m.
SOIL_PRESETS: dict[str, BekkerSoil] = {
    "dry_sand": BekkerSoil(
        n=1.1,
        k_c=0.99e3,
        k_phi=1528.43e3,
        c=1.04e3,
        phi_deg=28.0,
        K=0.010,
        name="dry_sand",
        source="Wong, Theory of Ground Vehicles (Table 2.3, dry sand, Land Locomotion Lab); "
        "K from the same text's range for sand",
    ),
    "sandy_loam": BekkerSoil(
        n=0.7,
        k_c=5.27e3,
        k_phi=1515.04e3,
        c=1.72e3,
        phi_deg=29.0,
        K=0.025,
        name="sandy_loam",
        source="Wong, Theory of Ground Vehicles (Table 2.3, sandy loam, 15% moisture, LLL)",
    ),
    "clayey_soil": BekkerSoil(
        n=0.5,
        k_c=13.19e3,
        k_phi=692.15e3,
        c=4.14e3,
        phi_deg=13.0,
        K=0.010,
        name="clayey_soil",
        source="Wong, Theory of Ground Vehicles (Table 2.3, clayey soil, 38% moisture, Thailand)",
    ),
    "lete_sand": BekkerSoil(
        n=0.79,
        k_c=102e3,
        k_phi=5301e3,
        c=1.3e3,
        phi_deg=31.1,
        K=0.012,
        name="lete_sand",
        source="Wong, Theory of Ground Vehicles (LETE sand, Wong 1980 measurements)",
    ),
    "lunar_nominal": BekkerSoil(
        n=1.0,
        k_c=1.4e3,
        k_phi=820e3,
        c=170.0,
        phi_deg=35.0,
        K=0.018,
        name="lunar_nominal",
        source="Lunar nominal soil (Bekker 1969), as tabulated in NASA NTRS 20220010732",
    ),
    "mars_dlr_simulant": BekkerSoil(
        n=0.8,
        k_c=5.79e3,
        k_phi=180e3,
        c=300.0,
        phi_deg=17.8,
        K=0.010,
        name="mars_dlr_simulant",
        source="DLR Mars soil simulant (n, k_c, k_phi, c, phi from the planetary terramechanics "
        "literature, found in one source only); K not published with them: 0.010 m assumed",
    ),
    "cmu_sandbox_sand": BekkerSoil(
        n=1.371,
        k_c=-2.374e5,
        k_phi=1.174e7,
        c=0.0,
        phi_deg=30.0,
        K=0.010,
        name="cmu_sandbox_sand",
        source="Bekker fit of the nine CMU sandbox plate tests (60, 80, 100 mm; C. Pavlov, Carnegie Mellon "
        "University, 2022, robomechanics/3d-terramechanics, MIT licence; tests/data/cmu-sandbox-plates/README.md) "
        "by `rover-soil identify tests/data/cmu-sandbox-plates/*.csv --out results/identify` (b = plate radius, "
        "per-test offsets; 95 % CI n 1.30-1.47, k_c -3.3e5 to -1.7e5, k_phi 8.9e6-1.6e7). c, phi, K not "
        "measured: defaults. Negative k_c: needs b > 0.020 m. Measured, and outside the env's default "
        "sampling ranges (n 1.37 > 1.1, k1 < 0): an out-of-distribution soil. Outside the plate sizes the "
        "Bekker form extrapolates poorly (docs/identify.md, Your own soil)",
    ),
}

#: Presets measured by this project (not from the literature); the env's default ranges were
#: drawn around the literature presets only.
MEASURED_PRESETS: tuple[str, ...] = ("cmu_sandbox_sand",)


def preset_names() -> list[str]:
    """Names accepted by :func:`soil_preset`."""
    return sorted(SOIL_PRESETS)


def soil_preset(name: str, width: float, **extra: Any) -> SoilParameters:
    """Reece-form parameters of the published soil ``name`` at wheel width ``width`` [m].

    Raises:
        ValueError: unknown preset name.
    """
    if name not in SOIL_PRESETS:
        raise ValueError(f"unknown soil preset {name!r}; known presets: {preset_names()}")
    return SOIL_PRESETS[name].to_reece(width, **extra)


_BEKKER_KEYS = {"n", "k_c", "k_phi", "c", "phi_deg", "K", "name", "source"}
#: Largest soil file read [bytes]: one flat mapping is a few hundred bytes.
SOIL_FILE_MAX_BYTES = 1 * 2**20


def load_soil(path: str | os.PathLike[str], width: float | None = None) -> SoilParameters:
    """Read a soil file: JSON (stdlib) or YAML (``.yml``/``.yaml``, needs PyYAML; ``safe_load``).

    The file holds one flat mapping, either the fields of :class:`SoilParameters` (Reece form,
    what :meth:`SoilParameters.from_dict` accepts; ``rover-soil identify`` writes these) or a
    Bekker-form soil with the keys of :class:`BekkerSoil` (``n``, ``k_c``, ``k_phi``, optional
    ``c``, ``phi_deg``, ``K``, ``name``, ``source``), converted at ``width``. Nothing in the file
    is executed; aliases, duplicate keys, non-regular files and files over 1 MiB are refused
    (:mod:`rover_soil_env.files`).

    Args:
        path: File path.
        width: Wheel width ``b`` [m]; needed for a Bekker-form file, and when given the modulus
            of a Reece-form soil is checked at it.

    Raises:
        ValueError: unreadable file, not a mapping, unknown keys, bad values (the path is named).
    """
    from .files import load_json, parse_yaml, read_text

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        values = load_json(path, "soil file", max_bytes=SOIL_FILE_MAX_BYTES)
    elif suffix in (".yml", ".yaml"):
        text = read_text(path, "soil file", max_bytes=SOIL_FILE_MAX_BYTES)
        try:
            import yaml  # noqa: F401 - parse_yaml needs it
        except ImportError:
            raise ValueError(
                f"reading the YAML soil file {str(path)!r} needs PyYAML (pip install pyyaml, or the 'rl' extra); "
                "or use the JSON file written next to it"
            ) from None
        values = parse_yaml(text, f"soil file {str(path)!r}")
    else:
        raise ValueError(f"soil file {str(path)!r} must end in .json, .yml or .yaml")
    if not isinstance(values, dict):
        raise ValueError(f"soil file {str(path)!r} must hold one mapping of soil fields, got {type(values).__name__}")
    try:
        if "k_c" in values or "k_phi" in values:
            unknown = sorted(set(values) - _BEKKER_KEYS)
            if unknown:
                raise ValueError(f"unknown Bekker soil field(s) {unknown}; allowed: {sorted(_BEKKER_KEYS)}")
            missing = [key for key in ("n", "k_c", "k_phi") if key not in values]
            if missing:
                raise ValueError(f"Bekker soil is missing required field(s) {missing}")
            if width is None:
                raise ValueError("a Bekker-form soil needs the wheel width to convert at (width=...)")
            bekker = BekkerSoil(
                n=values["n"],
                k_c=values["k_c"],
                k_phi=values["k_phi"],
                c=values.get("c", 0.0),
                phi_deg=values.get("phi_deg", 30.0),
                K=values.get("K", 0.01),
                name=values.get("name", ""),
                source=values.get("source", ""),
            )
            return bekker.to_reece(width)
        soil = SoilParameters.from_dict(values)
        if width is not None:
            soil.check_width(width)
        return soil
    except ValueError as exc:
        raise ValueError(f"soil file {str(path)!r}: {exc}") from None
