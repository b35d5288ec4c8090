"""The master engine: the system, its schedule, FMU instances and the stepping loop.

``system`` (components, connections, the study's wiring), ``schedule`` (step order,
algebraic loops), ``archive`` and ``fmu_check`` (what is safe to load), ``instance`` (one
loaded FMU, FMI 2.0 or 3.0), ``master`` (the fixed-step loop), ``recorder``, ``pool``.
It may import the layers below it (``cosim.errors``, ``cosim.interrupt``, ``fmus``, the
libraries); it needs only ``cosim.errors``, fmpy and numpy: the master speaks only FMI.
"""
