"""The one exception every configuration problem raises: ConfigError."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value, key or file is wrong.

    The string form is one line that starts with where the problem is: ``path: message`` or,
    for TOML syntax errors, ``path:line:col: message``.

    Parameters
    ----------
    path : str
        The config file as given by the caller (e.g. ``"fleetd.toml"``), or a source label such
        as ``"<overrides>"`` for values that did not come from a file.
    message : str
        What was wrong and, where possible, what would be right. Names the dotted key.
    key : str or None
        Dotted key of the offending setting (``"exploration.strategy"``), when there is one.
    line, column : int or None
        1-based position in the file, known for TOML syntax errors.
    """

    def __init__(
        self,
        path: str,
        message: str,
        *,
        key: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        self.path = path
        self.message = " ".join(message.split())
        self.key = key
        self.line = line
        self.column = column
        super().__init__(str(self))

    def __str__(self) -> str:
        if self.line is not None:
            column = f":{self.column}" if self.column is not None else ""
            return f"{self.path}:{self.line}{column}: {self.message}"
        return f"{self.path}: {self.message}"

    def __reduce__(self) -> tuple[object, ...]:
        # Keyword-only arguments do not survive the default exception pickling; errors cross
        # process boundaries when a worker validates a config.
        return (_rebuild, (self.path, self.message, self.key, self.line, self.column))


def _rebuild(
    path: str, message: str, key: str | None, line: int | None, column: int | None
) -> ConfigError:
    return ConfigError(path, message, key=key, line=line, column=column)
