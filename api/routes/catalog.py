"""``GET /v1/scenarios`` and ``GET /v1/setups``: what a job can run."""

from __future__ import annotations

from fastapi import APIRouter

from api.schemas import ScenarioOut, SetupOut
from wmds_service import runner

router = APIRouter(prefix="/v1", tags=["catalog"])


@router.get("/scenarios")
async def list_scenarios() -> list[ScenarioOut]:
    """Scenarios in the library (paper maneuvers, SUMO, highway-env, uploads)."""
    return [ScenarioOut.from_info(info) for info in runner.list_scenarios()]


@router.get("/setups")
async def list_setups() -> list[SetupOut]:
    """Control setups: kinOLC, dynOLC, kinCLC, dynCLC."""
    return [SetupOut(name=name) for name in runner.list_setups()]


def catalog_choices() -> dict[str, list[str]]:
    """Valid names by request field, for 422 bodies and the OpenAPI enums."""
    return {
        "scenario": [info.name for info in runner.list_scenarios()],
        "setup": list(runner.list_setups()),
    }


def parameter_keys() -> list[str]:
    """Dotted keys a job may override (``params``)."""
    return list(runner.parameter_keys())
