"""The FMUs: FMI-free adapters over the libraries, the FMI shells, and their build.

Inside an FMU (vendored): ``_core``, ``_fmi2`` / ``_fmi3``, ``_description``, the adapters
``plant``, ``controller``, ``pedal_source``, ``errors``. Host side: ``models`` (what is
built), ``vendor``, ``entry``, ``references``, ``keys``, ``bytecode``, ``wrapper_patch``,
``build``, ``cache``, ``host_env``, ``docs``, ``figures``. It imports the libraries,
``hmcvt_ports``, pythonfmu(3) and fmpy; never ``cosim``.
"""
