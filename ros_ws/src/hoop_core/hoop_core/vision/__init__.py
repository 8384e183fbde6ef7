"""Vision emulation: a pinhole camera watching fiducials on the hoop, and PnP on them."""
