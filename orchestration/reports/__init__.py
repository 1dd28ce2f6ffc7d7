"""The seed systems' reports (make auv, make helideck, make mpc): cases, metrics tables and figures."""
