"""Actuator blocks: a thruster with shaft dynamics, an azimuth thruster, thrust allocation by QP.

``BLOCKS`` maps each block's registry name (its FMU file stem) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "thruster": "components.actuators.thruster:Thruster",
    "azimuth_thruster": "components.actuators.thruster:AzimuthThruster",
    "thruster_bank": "components.actuators.thruster:ThrusterBank",
    "allocation_qp": "components.actuators.allocation:AllocationQp",
}
