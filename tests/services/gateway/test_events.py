"""Server push fan-out: notices from bus threads reach every open stream, in order; a slow stream resyncs."""

import asyncio
import json
import threading

from services.gateway.config import GatewayConfig, Principal
from services.gateway.events import EventHub, frame

ANN, BOB = Principal("ann", "operator"), Principal("bob", "viewer")


def parse(chunk: str) -> tuple[str, object]:
    kind, data = chunk.strip().split("\n")
    return kind.removeprefix("event: "), json.loads(data.removeprefix("data: "))


def test_frames_are_one_event_and_one_json_line() -> None:
    assert frame("session", {"a": [1, 2]}) == 'event: session\ndata: {"a":[1,2]}\n\n'


def test_notices_from_another_thread_reach_every_stream_in_order() -> None:
    async def main() -> list[list[tuple[str, object]]]:
        hub = EventHub()
        streams = [hub.stream({"n": i}, "t-ann", ANN) for i in range(2)]
        hellos = [parse(await s.__anext__()) for s in streams]
        assert hellos == [("hello", {"n": 0}), ("hello", {"n": 1})]
        assert len(hub) == 2
        t = threading.Thread(target=lambda: [hub.publish("robot", {"k": k}) for k in range(3)])
        t.start()
        t.join()
        got = [[parse(await s.__anext__()) for _ in range(3)] for s in streams]
        for s in streams:
            await s.aclose()
        assert len(hub) == 0  # closed streams are forgotten
        return got

    got = asyncio.run(main())
    assert got == [[("robot", {"k": k}) for k in range(3)]] * 2


def test_a_stream_that_falls_behind_gets_a_resync_and_the_newest_notice() -> None:
    async def main() -> list[tuple[str, object]]:
        hub = EventHub(max_queue=2)
        s = hub.stream({}, "t-ann", ANN)
        await s.__anext__()
        for k in range(5):
            hub.publish("robot", {"k": k})
        await asyncio.sleep(0.01)  # let the loop run the hand-overs
        out = [parse(await s.__anext__()) for _ in range(2)]
        await s.aclose()
        return out

    kind, _ = asyncio.run(main())[0]
    assert kind == "resync"


def test_a_reload_ends_the_streams_of_removed_or_re_roled_tokens_only() -> None:
    """Before, a stream stayed open on the token it was opened with: a token taken away kept
    receiving every session's and robot's changes until the page was closed."""

    async def main() -> tuple[list[tuple[str, object]], list[tuple[str, object]], int]:
        hub = EventHub()
        ann, bob, cid = hub.stream({}, "t-ann", ANN), hub.stream({}, "t-bob", BOB), hub.stream({}, "t-cid", ANN)
        for s in (ann, bob, cid):
            await s.__anext__()
        hub.publish("robot", {"k": 1})  # queued before the reload: dropped for an ended stream
        new = GatewayConfig("development", (("t-ann", ANN), ("t-bob", Principal("bob", "operator"))))
        ended = hub.recheck(new.lookup)
        assert hub.recheck(new.lookup) == 0  # each stream is ended once
        hub.publish("robot", {"k": 2})
        await asyncio.sleep(0.01)
        kept = [parse(await ann.__anext__()) for _ in range(2)]
        closing = [parse(await s.__anext__()) for s in (bob, cid)]
        for s in (bob, cid):
            assert [c async for c in s] == []  # ended after its revoked event
        await ann.aclose()
        assert len(hub) == 0
        return kept, closing, ended

    kept, closing, ended = asyncio.run(main())
    assert ended == 2
    assert kept == [("robot", {"k": 1}), ("robot", {"k": 2})]
    assert closing == [
        ("revoked", {"reason": "the gateway's tokens were reloaded: the token's role is now operator; connect again"}),
        ("revoked", {"reason": "the gateway's tokens were reloaded: the token is no longer accepted; connect again"}),
    ]
