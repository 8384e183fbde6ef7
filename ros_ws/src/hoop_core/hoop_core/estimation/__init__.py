"""Hoop state estimation: what the controller believes between and from measurements."""
