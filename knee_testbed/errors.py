"""The testbed's own exceptions: a caller can tell bad input from a broken install or a bug."""

from __future__ import annotations


class KneeTestbedError(Exception):
    """Base of every error the testbed raises on purpose (the CLI shows it as one line)."""


class PlantLibraryError(KneeTestbedError):
    """The drive-train plugin library is missing, or was built for another MuJoCo."""


class ModelFileError(KneeTestbedError):
    """An MJCF file that does not load as the knee's plant (unreadable, bad XML, a plugin
    config out of range)."""
