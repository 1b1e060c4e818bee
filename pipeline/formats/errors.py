"""The exceptions the command line prints as one line: bad input (exit 2), a failed stage (1)."""

__all__ = ["InputError", "StageFailed"]


class InputError(Exception):
    """Bad input from a file or the command line.

    The message always reads ``FILE: KEY: rule, got VALUE`` (KEY and VALUE when known), so the
    command line prints it as it is on one line and exits with status 2.
    """

    def __init__(self, origin: str, key: str | None, rule: str, got: object = ...):
        self.origin, self.key, self.rule, self.got = str(origin), key, rule, got
        text = f"{origin}: "
        if key:
            text += f"{key}: "
        text += rule
        if got is not ...:
            shown = repr(got)
            if len(shown) > 60:
                shown = shown[:57] + "..."
            text += f", got {shown}"
        super().__init__(" ".join(text.split()))

    def under(self, prefix: str) -> "InputError":
        """The same error for a document nested under ``prefix`` (an inline IFS in a config)."""
        key = f"{prefix}.{self.key}" if self.key else prefix
        return InputError(self.origin, key, self.rule, self.got)


class StageFailed(RuntimeError):
    """A stage could not finish (frames that failed, ffmpeg); the message says what."""
