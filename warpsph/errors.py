"""Exceptions that the command line turns into one line and an exit code."""


class ConfigError(Exception):
    """Bad input (scene file, override, path): exit code 2, one line naming the key or file."""


class SimulationDiverged(Exception):
    """The run became unphysical (NaN, runaway density): exit code 3, manifest status ``diverged``."""

    def __init__(self, criterion: str, message: str):
        super().__init__(message)
        self.criterion = criterion


class OutputError(ConfigError):
    """The output directory cannot be written (read-only, full): exit code 2."""
