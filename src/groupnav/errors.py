"""User-facing errors: the CLI prints them without a traceback and exits 2."""


class GroupnavError(Exception):
    """A mistake in the user's input (file, flag, config) with a message saying how to fix it."""


class DataFormatError(GroupnavError):
    """A data file that does not follow its documented format; the message names FILE:LINE."""


class MissingWeights(GroupnavError):
    """A neural model has no trained weights for the requested split; the message names the command that trains them."""
