"""The paper's start study: settings, runs, metrics, tables, figures, results."""
