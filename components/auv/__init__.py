"""Blocks of the auv package (seed 000): globally nonsingular PPC of the ODIN AUV on SE(3).

An, Liao, Jia, Jiang, J. Mar. Sci. Eng. 2026, 14(5), 417; implementable spec
``docs/seeds/auv.md``. FMI-free maths: ``model`` (M, C, D, G), ``se3`` (tracking errors),
``ppc`` (bounds, Phi_p, error transformations), the blocks below, and ``metrics``.

Closed loop (scenarios/auv): ref, dist -> plant -> observer/controller -> saturation_6 -> plant;
saturation delta -> compensator -> controller.

``BLOCKS`` maps each block's registry name (also its FMU file stem, unique across the
project) to "module:Class". The registry in components/registry.py merges every package's map.
"""
BLOCKS: dict[str, str] = {
    "auv_plant": "components.auv.plant:AuvPlant",
    "auv_reference": "components.auv.reference:AuvReference",
    "auv_disturbance": "components.auv.disturbance:AuvDisturbance",
    "auv_controller": "components.auv.controller:AuvController",
    "auv_observer": "components.auv.observer:AuvObserver",
    "auv_compensator": "components.auv.compensator:AuvCompensator",
}
