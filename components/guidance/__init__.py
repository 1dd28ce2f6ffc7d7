"""DP and guidance blocks: passive wave-filtering observer, set-point reference model, LOS guidance.

``BLOCKS`` maps each block's registry name (its FMU file stem) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "passive_observer": "components.guidance.observer:PassiveObserver",
    "setpoint_reference": "components.guidance.reference:SetpointReference",
    "los_guidance": "components.guidance.los:LosGuidance",
}
