"""Control blocks: PID, integrator, rate limiter, dead band, quantiser, linear systems and
filters, signed sums and signal routing (issue 26).

``BLOCKS`` maps registry names (FMU file stems) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "pid": "components.control.pid:Pid",
    "integrator": "components.control.nonlinear:Integrator",
    "rate_limiter": "components.control.nonlinear:RateLimiter",
    "dead_band": "components.control.nonlinear:DeadBand",
    "quantiser": "components.control.nonlinear:Quantiser",
    "transfer_function": "components.control.linear:TransferFunction",
    "transfer_function_sp": "components.control.linear:TransferFunctionSP",
    "state_space": "components.control.linear:StateSpace",
    "lowpass_1": "components.control.linear:Lowpass1",
    "lowpass_2": "components.control.linear:Lowpass2",
    "notch": "components.control.linear:Notch",
    "sum_n": "components.control.routing:SumN",
    "mux_3": "components.control.routing:Mux3",
    "demux_3": "components.control.routing:Demux3",
    "mux_6": "components.control.routing:Mux6",
    "demux_6": "components.control.routing:Demux6",
}
