"""graspbridge.bridge: maps the simulated hand's 25-DOF chain onto the servos of a real hand.

The data flows one way: scenario -> simulation state -> joint targets -> joint map -> bus -> servos;
read-backs flow back into the log. Vendor SDKs are imported only when a bus that needs them opens.
"""

from sim import __version__

__all__ = ["__version__"]
