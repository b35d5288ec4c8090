"""Exchange formats: a system written and read as SSP, or built into one FMU Container.

``ssp`` (SSP 1.0 write and read, untrusted archives extracted safely) and ``container``
(a system as an FMU Container, extra ``export``). Generic: they take a ``System`` and know
nothing of the study; they import the engine and the layers below it (the study's own
exports are ``cosim.study.export``).
"""
