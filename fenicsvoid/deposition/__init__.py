# SPDX-License-Identifier: MIT
"""Macro deposition flow: planar nozzle, gap and bead with a computed free surface (spec 07)."""
