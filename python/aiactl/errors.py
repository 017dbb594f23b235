"""Exceptions raised by aiactl for bad input.

Every error raised for a user's input is a :class:`ConfigError` (a
``ValueError``) whose message names the file, line or field and says what
would be accepted.  The CLI turns these into exit code 2 without a traceback.
"""

from __future__ import annotations

__all__ = ["AiactlError", "ConfigError", "CoreError", "AiactlWarning"]


class AiactlError(Exception):
    """Base class of aiactl's exceptions."""


class ConfigError(AiactlError, ValueError):
    """Bad user input: a configuration, a file, a plant or an option.

    Parameters
    ----------
    message : str
        What is wrong and what would be accepted.
    source : str, optional
        File (and line) or field the message is about; prefixed to the message.

    Examples
    --------
    >>> from aiactl import PI
    >>> try:
    ...     PI(kp=float("nan"))
    ... except ConfigError as exc:
    ...     print(exc)
    kp must not be NaN
    >>> print(ConfigError("no [plant] table", "rig.toml"))
    rig.toml: no [plant] table
    """

    def __init__(self, message: str, source: str | None = None) -> None:
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


class AiactlWarning(UserWarning):
    """Something a user should know about a result that is still valid (the CLI prints it on stderr).

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warnings.warn("exported at another dt", AiactlWarning)
    >>> caught[0].category.__name__
    'AiactlWarning'
    """


class CoreError(AiactlError, RuntimeError):
    """The C core refused a call (its status message is included).

    Examples
    --------
    >>> issubclass(CoreError, RuntimeError)
    True
    """
