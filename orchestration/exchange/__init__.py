"""Exchange with other tools, above the master: the SSP and OSP writers (ssp_write, osp_write), the FMU catalogue,
the subsystem export (fmu_export/) and --swap (swap/). The readers are in orchestration/formats/."""
