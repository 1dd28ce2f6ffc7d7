"""Blocks of the helideck package (seed 001: active helideck with saturation-triggered PPC).

Li, Hu, Du, J. Mar. Sci. Eng. 13 (2025) 1949; spec ``helideck_stb_ppc.md``. Loop of the paper::

    ship motion --tau_s--> plant <--d_L-- landing load
    plant --q, qdot--> ADE --f_hat--> controller --tau_c--> saturation_3 --tau--> plant
    saturation_3 --delta_tau--> controller, ADE;  controller --z2--> ADE

``BLOCKS`` maps each block's registry name (also its FMU file stem, unique across the
project) to "module:Class". The registry in components/registry.py merges every package's map.
The saturation is the generic ``saturation_3``.
"""
BLOCKS: dict[str, str] = {
    "helideck_plant": "components.helideck.plant:HelideckPlant",
    "helideck_ship_motion": "components.helideck.waves:HelideckShipMotion",
    "helideck_two_tone": "components.helideck.waves:HelideckTwoTone",
    "helideck_landing_load": "components.helideck.landing:HelideckLandingLoad",
    "helideck_stb_ppc": "components.helideck.controller:HelideckStbPpc",
    "helideck_conventional_ppc": "components.helideck.controller:HelideckConventionalPpc",
    "helideck_ade": "components.helideck.ade:HelideckAde",
}
