"""Packet codecs for the servo wire protocols (Dynamixel 1.0/2.0, Feetech SCS/STS): pure functions."""
