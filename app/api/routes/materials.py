"""``/v1/materials``: the catalogue of cable materials (the paper's Table 1)."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, Field

from sim import MATERIALS

router = APIRouter(prefix="/materials", tags=["materials"])


class MaterialOut(BaseModel):
    name: str
    youngs_modulus: float = Field(..., description="E [Pa]")
    density: float = Field(..., description="rho [kg/m^3]")
    tensile_strength: float = Field(..., description="[Pa]")
    elongation_at_break: float = Field(..., description="Strain at break, as a fraction [-]")


class MaterialList(BaseModel):
    items: list[MaterialOut]
    total: int


@router.get("", response_model=MaterialList, operation_id="materials-list", summary="Cable materials")
def materials() -> MaterialList:
    """Names usable as ``net.material``; a custom material object with the same fields is accepted too."""
    items = [MaterialOut(**material.model_dump()) for material in MATERIALS.values()]
    return MaterialList(items=items, total=len(items))
