"""The exceptions the command line prints as one line: bad input (exit 2), a failed stage (1)."""

import re

__all__ = ["InputError", "StageFailed", "excerpt", "key_label", "kind_of", "EXCERPT_CHARS"]

# An error quotes at most this many characters of a value: enough to recognise it, never a
# file's contents (a value may be a list of 10^8 items built from YAML aliases, or a line of a
# system file that someone pointed a config at).
EXCERPT_CHARS = 40
_PLAIN_KEY = re.compile(r"[A-Za-z0-9_-]{1,40}")


def excerpt(value: object, limit: int = EXCERPT_CHARS) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, in time and memory bounded by it.

    Containers are walked only as far as the excerpt reaches (every step writes at least one
    character), so a huge, deeply nested or self-referencing value costs no more than a small
    one.

    >>> excerpt([1, [2, 3], {"a": "b"}])
    "[1, [2, 3], {'a': 'b'}]"
    >>> excerpt(list(range(10**6)), 20)
    '[0, 1, 2, 3, 4, 5...'
    """
    parts: list[str] = []
    room = [limit + 1]          # characters still wanted; the walk stops when it reaches 0

    def emit(text: str) -> None:
        text = text[:max(room[0], 0)]
        parts.append(text)
        room[0] -= len(text)

    def walk(item: object) -> None:
        if room[0] <= 0:
            return
        if isinstance(item, (list, tuple)):
            emit("[" if isinstance(item, list) else "(")
            for k, child in enumerate(item):
                if room[0] <= 0:
                    return
                if k:
                    emit(", ")
                walk(child)
            emit("]" if isinstance(item, list) else ")")
        elif isinstance(item, dict):
            emit("{")
            for k, (key, child) in enumerate(item.items()):
                if room[0] <= 0:
                    return
                if k:
                    emit(", ")
                walk(key)
                emit(": ")
                walk(child)
            emit("}")
        elif isinstance(item, (str, bytes)):
            emit(repr(item[:room[0] + 1]))
        elif isinstance(item, int) and not isinstance(item, bool) and item.bit_length() > 128:
            # Written in full it could run to thousands of digits (or refuse to be written).
            bits = item.bit_length()
            emit(f"{float(item):.3g}" if bits <= 1000
                 else f"<an integer of about {int(bits * 0.30103)} digits>")
        else:
            emit(repr(item)[:room[0] + 1])

    walk(value)
    text = "".join(parts)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def key_label(key: object) -> "str | None":
    """A document's key as it may be shown in a key path: a plain name, else None.

    Keys that are not plain names (``root:x:0:0:...``, a 2 kB string, a list) are never
    quoted: a file that is not a config at all must not have its lines printed.
    """
    if isinstance(key, bool) or not isinstance(key, (str, int)):
        return None
    text = str(key) if not isinstance(key, int) or key.bit_length() < 128 else ""
    return text if _PLAIN_KEY.fullmatch(text) else None


def kind_of(value: object) -> str:
    """What a value is, in words, for messages that must not quote it ('a string')."""
    if value is None:
        return "nothing"
    # bool before int: True is an int too.
    for kind, words in ((bool, "true or false"), (int, "an integer"), (float, "a number"),
                        (str, "a string"), (list, "a list"), (dict, "a mapping")):
        if isinstance(value, kind):
            return words
    return f"a {type(value).__name__}"


def _one_printable_line(text: str) -> str:
    """Whitespace (newlines included) as single spaces; other unprintables escaped."""
    text = " ".join(text.split())
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text)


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
            text += f", got {excerpt(got)}"
        super().__init__(_one_printable_line(text))

    def __reduce__(self):
        # Rebuilt from its parts, as raised: a forked process hands it to the film's (runner).
        return (type(self), (self.origin, self.key, self.rule, self.got))

    def under(self, prefix: str) -> "InputError":
        """The same error for a document nested under ``prefix`` (an inline IFS in a config)."""
        key = f"{prefix}.{self.key}" if self.key else prefix
        return InputError(self.origin, key, self.rule, self.got)


class StageFailed(RuntimeError):
    """A stage could not finish (frames that failed, ffmpeg); the message says what."""
