"""A document's format version: read from 1 to the newest, a newer one named as such."""

import pytest

from shared.formats import newer_format, unreadable_format


@pytest.mark.parametrize("version", [1, 2, 3])
def test_every_version_up_to_the_newest_is_read(version: int) -> None:
    assert unreadable_format("style", version, 3) is None and not newer_format(version, 3)


def test_a_newer_version_says_a_newer_prefleet_wrote_it() -> None:
    assert newer_format(4, 3)
    assert unreadable_format("style", 4, 3) == (
        "a style format version this prefleet reads (1 to 3); this one was written by a newer prefleet"
    )


@pytest.mark.parametrize("version", [0, -1, True, 1.0, "1", None])
def test_what_is_no_version_is_refused_without_blaming_a_newer_prefleet(version: object) -> None:
    assert not newer_format(version, 3)
    assert unreadable_format("rules", version, 3) == "a rules format version this prefleet reads (1 to 3)"
