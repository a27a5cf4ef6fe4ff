"""What several subcommands parse alike: ``--set NAME=VALUE`` pairs and output paths."""

from __future__ import annotations


def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_sets(items: list[str]) -> dict:
    """``NAME=VALUE`` pairs to a dict; ValueError names a malformed item."""
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--set {item!r}: must be NAME=VALUE")
        out[name.strip()] = _parse_value(value.strip())
    return out


def check_out_path(flag: str, path: str, directory: bool = False) -> None:
    """Refuse an output path that cannot be written, before any work: its folder must
    exist and be writable (``directory``: the path is a folder, made if missing, so its
    nearest existing ancestor must be a writable folder) and it must not be a folder
    (or, for ``directory``, a file)."""
    import os

    target = os.path.abspath(path)
    if directory:
        if os.path.exists(target) and not os.path.isdir(target):
            raise ValueError(f"{flag} {path!r}: exists and is not a folder")
        parent = target
        while not os.path.exists(parent):
            parent = os.path.dirname(parent)
    else:
        if os.path.isdir(target):
            raise ValueError(f"{flag} {path!r}: is a folder; give a file name")
        parent = os.path.dirname(target)
        if not os.path.isdir(parent):
            raise ValueError(f"{flag} {path!r}: the folder {parent!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path!r}: the folder {parent!r} is not writable")


PLUGIN_HELP = ("a plugin: a .py file (or a module's dotted name) that registers controller or "
               "contact laws (core.plugins), loaded before the other options are read, so its "
               "architectures, environments, scenarios and dotted parameters (name.kp) are "
               "accepted; repeatable")


def plugin_sources(argv: list[str]) -> list[str]:
    """The values of every ``--plugin PATH`` / ``--plugin=PATH`` in ``argv``, in order
    (read before the parser is built: its choices include what the plugins register)."""
    out, it = [], iter(argv)
    for arg in it:
        if arg == "--":
            break
        if arg == "--plugin":
            value = next(it, None)
            if value is None or value.startswith("-"):
                raise ValueError("--plugin: give a plugin file (PATH.py) or module")
            out.append(value)
        elif arg.startswith("--plugin="):
            out.append(arg.partition("=")[2])
    return out


def load_plugins(argv: list[str]) -> list[str]:
    """Load the plugins ``argv`` names (core.plugins.load, which names a refused file in
    its ValueError); returns the names they registered."""
    from pathlib import Path

    from core import plugins

    names = []
    for source in plugin_sources(argv):
        if not source:
            raise ValueError("--plugin: give a plugin file (PATH.py) or module")
        if source.endswith(".py") and not Path(source).is_file():
            raise ValueError(f"--plugin {source!r}: no such file")
        names += plugins.load(source)
    return names


def add_plugin_option(parser) -> None:
    """The repeatable ``--plugin PATH`` of a subcommand (read early by :func:`load_plugins`;
    argparse only lists it and keeps it out of the unrecognised arguments)."""
    parser.add_argument("--plugin", action="append", metavar="PATH", help=PLUGIN_HELP)
