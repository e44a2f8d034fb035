"""freeswing verification: scenarios, in-process loop, FMU build, co-simulation master, requirements,
monitors, campaigns, falsification and reports."""

__version__ = "0.1.0"
