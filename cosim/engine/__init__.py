"""The master engine: the system, its schedule, FMU instances and the stepping loop."""
