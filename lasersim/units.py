"""Unit factors between the code's SI lengths and the millimetres of the paper, data files and reports.

Code and models work in metres (DESIGN.md). Millimetres enter from the paper's numbers,
``assets/lasers.csv`` and cavity CSV files, and leave in reports (keys ending ``_mm``,
``_mm3``); each conversion uses one of these factors, once, where it happens.
"""

M_PER_MM = 1e-3
"""Metres per millimetre: ``length_mm * M_PER_MM`` is in metres."""

MM_PER_M = 1e3
"""Millimetres per metre: ``length_m * MM_PER_M`` is in millimetres."""

MM3_PER_M3 = 1e9
"""Cubic millimetres per cubic metre: ``volume_m3 * MM3_PER_M3`` is in mm^3."""
