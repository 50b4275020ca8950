"""Helpers shared by several testbenches: AXI4-Lite master (axil), register-block model
(regmodel), tone-path stream source and word comparison (tone_tb)."""
