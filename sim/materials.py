"""Cable materials: the paper's Table 1 and user-defined ones."""

from __future__ import annotations

from pydantic import ConfigDict, Field

from sim.section import Section


class Material(Section):
    """A homogeneous, linear-elastic cable material."""

    model_config = ConfigDict(frozen=True)

    name: str = Field("custom", min_length=1, max_length=64, description="Name used in tables and filters")
    youngs_modulus: float = Field(..., gt=1e6, le=2e12, description="Young's modulus E [Pa]")
    density: float = Field(..., gt=1.0, le=25000.0, description="Density rho [kg/m^3]")
    tensile_strength: float = Field(..., gt=0.0, le=1e11, description="Tensile strength [Pa]")
    elongation_at_break: float = Field(
        ..., gt=0.0, le=1.0, description="Strain at which the cable breaks, as a fraction [-] (0.028 = 2.8 %)"
    )


# SPEC Table 1 (the paper's Table 1): E [GPa], elongation at break [%], density [g/cm^3], strength [GPa].
MATERIALS: dict[str, Material] = {
    "spectra": Material(
        name="spectra", youngs_modulus=79e9, elongation_at_break=0.036, density=970.0, tensile_strength=2.6e9
    ),
    "kevlar": Material(
        name="kevlar", youngs_modulus=130e9, elongation_at_break=0.028, density=1440.0, tensile_strength=3.6e9
    ),
    "zylon": Material(
        name="zylon", youngs_modulus=180e9, elongation_at_break=0.035, density=1540.0, tensile_strength=5.8e9
    ),
    "carbon_fibre": Material(
        name="carbon_fibre",
        youngs_modulus=230e9,
        elongation_at_break=0.015,
        density=1760.0,
        tensile_strength=3.5e9,
    ),
}

# Other spellings people use for the same materials.
ALIASES = {
    "honeywell_spectra": "spectra",
    "honeywell spectra": "spectra",
    "carbon_fiber": "carbon_fibre",
    "carbon fibre": "carbon_fibre",
    "carbon fiber": "carbon_fibre",
    "carbon": "carbon_fibre",
}


def lookup_material(name: str) -> Material:
    """Return the catalogue material called ``name`` (case-insensitive, aliases accepted).

    Raises
    ------
    ValueError
        If the name is not in the catalogue; the message lists the allowed names.
    """
    key = name.strip().lower()
    key = ALIASES.get(key, key)
    if key not in MATERIALS:
        allowed = ", ".join(MATERIALS)
        raise ValueError(f"unknown material {name!r}; allowed: {allowed}, or a custom material object")
    return MATERIALS[key]
