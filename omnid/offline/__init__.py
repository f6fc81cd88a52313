"""Offline studies: batch runs, summary metrics, sweep grids and figures (no bus, no zenoh)."""
