"""The version of tetsprite (read by setup.cfg and ``tetsprite --version``)."""

__version__ = "0.2.0"
