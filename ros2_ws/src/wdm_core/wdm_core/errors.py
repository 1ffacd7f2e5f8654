"""Errors raised by wdm_core code."""


class ConfigError(ValueError):
    """An invalid configuration value.

    ``ConfigError(param, message)``: ``param`` names the offending parameter or
    field, ``message`` says what is wrong and how to fix it.
    ``str(err) == "invalid parameter '<param>': <message>"``.
    """

    def __init__(self, param: str, message: str) -> None:
        self.param = param
        self.message = message
        super().__init__(f"invalid parameter '{param}': {message}")

    def __reduce__(self) -> tuple[type, tuple[str, str]]:  # keep pickling/copying working with two arguments
        return (ConfigError, (self.param, self.message))
