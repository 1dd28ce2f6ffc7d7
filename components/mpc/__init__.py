"""Blocks of the mpc package (seed 002: constrained MPC for the AUV Squid pitch loop).

``BLOCKS`` maps each block's registry name (also its FMU file stem, unique across the
project) to "module:Class". The registry in components/registry.py merges every package's map.

Loop (one FMU each)::

    ref --> mpc --u--> plant --y--> est --x_hat--> mpc
             |                       ^
             +------ u (delay 1) ----+
"""
BLOCKS: dict[str, str] = {
    "mpc_plant": "components.mpc.plant:SquidPlant",
    "mpc_estimator": "components.mpc.estimator:KalmanEstimator",
    "mpc_controller": "components.mpc.controller:MpcController",
    "mpc_pulse": "components.mpc.sources:PulseSource",
}
