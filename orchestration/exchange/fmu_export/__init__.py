"""``export-fmu``: a subsystem of a scenario as one FMU. export_fmu over subsystem (the plan), subsystem_build
(FMPy's Container FMU), subsystem_master and subsystem_slave (our master inside a PythonFMU FMU), and
subsystem_scenario (the scenario rewired to use it)."""
