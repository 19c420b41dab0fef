"""The exceptions of the rtlm package: the CLI's exit categories and messages (docs/python.md)."""


class Error(Exception):
    """A run or a query that the rtlm command would end with a non-zero exit code.

    str(e) and e.message are the text the CLI prints on stderr for the same call (its last
    message, "rtlm: ..."); e.exit_code the CLI's exit code; e.log everything the run printed
    (warnings included); e.report the partial Report when the run got far enough to write
    one (run errors and interrupts), else None.
    """

    exit_code = 1

    def __init__(self, message, log="", report=None):
        super().__init__(message)
        self.message = message
        self.log = log
        self.report = report


class ConfigError(Error):
    """Exit code 2: a usage or configuration error (unknown scene, unknown or out-of-range
    parameter, bad option); nothing ran."""

    exit_code = 2


class RunError(Error):
    """Exit code 1: the run failed (a fault, a deadlock, a scene that cannot be built, a
    failed output) or was stopped; .report holds what it had done when it wrote one."""

    exit_code = 1


class Interrupted(RunError):
    """Exit code 1: the run was stopped by its `stop` callable before its last frame
    (Ctrl-C raises KeyboardInterrupt instead); .report holds the partial results."""


def error_for(exit_code, message, log="", report=None):
    """The exception for an exit code of the rtlm command (1 or 2)."""
    cls = ConfigError if exit_code == ConfigError.exit_code else RunError
    e = cls(message, log, report)
    e.exit_code = exit_code
    return e
