"""Dynamic positioning and heading control blocks: Fossen's pole-placement PID controllers and
the pseudo-inverse thrust allocation (Fossen 2021, Ch. 11-12, 15-16).

    vessel --eta, nu--> dp_pid --tau--> pinv_allocation_3x6 --n_c--> vessel
    vessel --psi, r--> heading_pp_autopilot --tau_N--> pinv_allocation_2x2 --n_c--> vessel

``BLOCKS`` maps each block's registry name (its FMU file stem) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "dp_pid": "components.dp.dp_pid:DpPid",
    "heading_pp_autopilot": "components.dp.heading:HeadingPpAutopilot",
    "pinv_allocation_3x6": "components.dp.allocation:PinvAllocation3x6",
    "pinv_allocation_2x2": "components.dp.allocation:PinvAllocation2x2",
}
