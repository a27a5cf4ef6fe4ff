"""The command line: ``yanksim`` and its subcommands.

- :mod:`.main`: the parser and the subcommands (``serve``, ``run``, ``params``, ...).
- :mod:`.sweep`: ``yanksim sweep``.
- :mod:`.transparency`: ``yanksim transparency``.
"""
