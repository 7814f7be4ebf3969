"""Format versions of prefleet's own documents (a driving style, the fleet document, the rules'
GeoJSON): one this prefleet reads, or why not.

A document carries the version of the format it was written in; one without it is of format 1,
as it was written before the field. A higher version than this prefleet's newest was written by
a newer prefleet and is refused before its fields are read, so that its new fields are never
dropped without a word nor refused as unknown.
"""

from __future__ import annotations


def newer_format(version: object, newest: int) -> bool:
    """Whether ``version`` is a format version above ``newest``: written by a newer prefleet."""
    return isinstance(version, int) and not isinstance(version, bool) and version > newest


def unreadable_format(what: str, version: object, newest: int) -> str | None:
    """What is expected of ``version`` when this prefleet cannot read it (None: it can).

    Parameters
    ----------
    what : str
        The document, as the message names it ("style", "rules", "fleet document").
    version : object
        The version the document carries (an integer from 1 to ``newest`` is read).
    newest : int
        The newest format version this prefleet writes.

    Returns
    -------
    str or None
        E.g. ``"a style format version this prefleet reads (1 to 1); this one was written by a
        newer prefleet"``, for an :class:`~shared.errors.InvalidInput` naming the version's field.
    """
    if isinstance(version, int) and not isinstance(version, bool) and 1 <= version <= newest:
        return None
    return f"a {what} format version this prefleet reads (1 to {newest})" + (
        "; this one was written by a newer prefleet" if newer_format(version, newest) else ""
    )
