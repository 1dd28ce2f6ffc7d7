"""Vessel models in Fossen's notation (NED, SNAME): eta = NED pose, nu = body velocities.

Nomoto yaw models, a 3-DOF manoeuvring model, the Fossen-Sagatun-Sorensen (1996) supply vessel
and the Otter USV; the shared kinematics in :mod:`components.vessels.kinematics`.

``BLOCKS`` maps each block's registry name (its FMU file stem) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "nomoto_1": "components.vessels.nomoto:Nomoto1",
    "nomoto_2": "components.vessels.nomoto:Nomoto2",
    "manoeuvring_3dof": "components.vessels.manoeuvring:Manoeuvring3",
    "supply_vessel": "components.vessels.supply:SupplyVessel",
    "otter": "components.vessels.otter:Otter",
}
