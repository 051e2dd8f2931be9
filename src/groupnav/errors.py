"""User-facing errors: the CLI prints them without a traceback and exits 2."""


class GroupnavError(Exception):
    """A mistake in the user's input (file, flag, config) with a message saying how to fix it."""


class DataFormatError(GroupnavError):
    """A data file that does not follow its documented format; the message names FILE:LINE."""


class MissingWeights(GroupnavError):
    """A neural model has no trained weights for the requested split; the message names the command that trains them."""


def check_ranges(config: object, section: str, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()) -> None:
    """Refuse a config (a dataclass) with a field outside its range, naming it as ``--set``
    does (``section.field``). A field that is None is off and passes; NaN fails both tests."""
    for names, low_ok, want in ((positive, lambda v: v > 0, "> 0"), (non_negative, lambda v: v >= 0, ">= 0")):
        for name in names:
            value = getattr(config, name)
            if value is not None and not low_ok(value):
                raise GroupnavError(f"{section}.{name} must be {want}, got {value}")
