"""Readers of other tools' formats, below the master: which format a file is (sniff), SSP 1.0 (ssp_read over
ssp_schema, ssp_units) and the Open Simulation Platform's (osp_read over osp_md). They import nothing from master/."""
