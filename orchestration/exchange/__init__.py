"""Exchange with other tools: SSP 1.0 read and write, the swap diff of two FMUs' interfaces, the FMU catalogue."""
