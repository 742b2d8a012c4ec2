"""The version of brdfactor (one place: the package, the CLI and the files it writes)."""

__version__ = "0.2.0"
