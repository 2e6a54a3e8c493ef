"""The one exception type the benchmark raises for bad input."""


class XMagicalError(ValueError):
    """Bad input to the benchmark: an unknown name, a malformed action, a bad option.

    A ``ValueError`` so that callers who already catch that keep working; the message
    always names what was wrong and what is allowed.
    """
