"""The paper's start study: settings, runs, metrics, tables, figures, results, exports.

``settings``, ``strategies`` (by name, from ``fuzzy_ctrl.strategies``), ``overrides``,
``locate`` (the FMUs), ``profiles``, ``runs``, ``metrics``, ``tables``, ``provenance``,
``results`` (the results folder), ``plots``, ``report`` (a study or an ``.ssp`` as a
command), ``compare``, ``reference`` (the closed-loop reference), ``export`` (``.ssp``
and FMU Container of the study). It imports the engine, the exchange formats and below.
"""
