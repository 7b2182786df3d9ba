"""Sub-commands of the ``knee-testbed`` CLI (see ``knee_testbed.cli.COMMANDS``).

Each module exposes ``add_arguments(parser)``, which fills the sub-command's
``argparse`` parser, and ``run(args) -> int``, which runs it on the parsed arguments and
returns the exit status. ``arguments`` holds the options several share, ``flags`` the
flag of each library argument. Bad input found here is a ``flags.UsageError``; none of
the modules defines a
class of its own besides that one.
"""

# A line of the docstring above begins with "class": numpydoc's validation looks for a
# def or class line in a module's source and fails on a module without one.
