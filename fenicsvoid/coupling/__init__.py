# SPDX-License-Identifier: MIT
"""Multiscale coupling: macro streamlines, the fibre along them, effective domain (spec 07 §2–4)."""
