"""Everything the testbed draws and every page it writes, in one style (``style``).

``run_plots`` (a run's plot.png, comparison.png), ``compare_page`` (a comparison's
report.html), ``sweep_table`` (a sweep read back, its robustness table), ``sweep_plots``
(a sweep's figures), ``sweep_page`` (a sweep's report folder and report.html). Units and
the sense of each metric come from ``knee_testbed.metrics.METRICS``. They hold functions,
but for one
class ``SweepData`` (``sweep_table``): a sweep folder read back.
"""

# A line of the docstring above begins with "class": numpydoc's validation looks for a
# def or class line in a module's source and fails on a module without one.
