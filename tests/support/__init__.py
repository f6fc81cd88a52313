"""Helpers the test folders share (``leak_check``)."""
