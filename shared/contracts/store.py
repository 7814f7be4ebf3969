"""spec_store's operations: maps, specification versions, session event logs, the fleet document."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, model_validator

from shared.contracts.base import Contract, Problem
from shared.contracts.common import (
    GridMsg,
    Id,
    LatticeSettings,
    MapHash,
    Name,
    PointOfInterestMsg,
    RobotPathMsg,
    TaskMsg,
    Text,
    Version,
)
from shared.contracts.planner import StyleRef
from shared.formats import newer_format, unreadable_format

GeoJson = Annotated[dict[str, Any], Field(description="a GeoJSON FeatureCollection of rules, map-frame metres")]
Weights = Annotated[list[float | None], Field(max_length=100_000)]
"""Learned weights, one per constraint (seconds per unit of its feature); None: not learned, its written weight."""


class MapPut(Contract):
    map: GridMsg
    lattice: LatticeSettings | None = Field(default=None, description="the site's lattice for new specs on this map")


class MapPutReply(Contract):
    """The map as stored: a map stored already keeps its name and lattice (``created`` false)."""

    map_hash: MapHash
    created: bool
    lattice: LatticeSettings
    name: str = Field(description="the stored map's name (a map stored already keeps its first)")
    pois: list[PointOfInterestMsg] = Field(description="the stored map's points of interest")


class MapGet(Contract):
    map_hash: MapHash


class MapGetReply(Contract):
    map: GridMsg
    lattice: LatticeSettings


class MapPoisPut(Contract):
    """Replace a stored map's points of interest (the cells, and so the hash, stay as they are)."""

    map_hash: MapHash
    pois: Annotated[list[PointOfInterestMsg], Field(max_length=10_000)]


class MapPoisReply(Contract):
    map_hash: MapHash
    pois: list[PointOfInterestMsg]


class SpecVersionMsg(Contract):
    """One immutable version of a specification."""

    spec_id: str
    version: int
    parent: int | None
    map_hash: str
    author: str
    message: str
    created_at: str
    geojson: dict[str, Any]
    weights: list[float | None] | None = Field(
        description="learned weights (one per constraint, seconds per unit of its feature; null: not learned, the"
        " constraint's written weight), none before learning"
    )
    lattice: LatticeSettings


class SpecCreate(Contract):
    spec_id: Id
    map_hash: MapHash
    geojson: GeoJson
    author: Name
    message: Text
    lattice: LatticeSettings | None = None


class SpecUpdate(Contract):
    spec_id: Id
    base_version: Version
    geojson: GeoJson
    author: Name
    message: Text
    weights: Weights | None = None
    lattice: LatticeSettings | None = None


class SpecGet(Contract):
    spec_id: Id
    version: Version | None = None


class SpecList(Contract):
    """The latest version of every spec; with ``spec_id``, that spec's versions oldest first:
    those after version ``after``, at most ``limit`` (None: every one)."""

    spec_id: Id | None = None
    after: Annotated[int, Field(ge=0, le=2**53)] = 0
    limit: Annotated[int, Field(ge=1)] | None = None


class SpecListReply(Contract):
    versions: list[SpecVersionMsg]


class SpecDiff(Contract):
    spec_id: Id
    a: Version
    b: Version


class WeightChange(Contract):
    """One constraint whose weight differs between two versions (``None``: not learned, the
    constraint's initial weight; a constraint only in one version has ``None`` on the other side)."""

    constraint: str = Field(description="the constraint's label, e.g. main-road/lane1/against")
    rule_id: str
    rule_name: str
    old: float | None
    new: float | None


class SpecDiffReply(Contract):
    added: list[str]
    removed: list[str]
    changed: list[str]
    weights: list[WeightChange] = Field(default_factory=list, description="learned weights that changed")


class SpecRevert(Contract):
    spec_id: Id
    to_version: Version
    author: Name
    message: Text | None = None


class LogAppend(Contract):
    session_id: Id
    idem_key: Annotated[str, Field(min_length=1, max_length=200)]
    kind: Annotated[str, Field(min_length=1, max_length=64)]
    body: bytes


class LogAppendReply(Contract):
    seq: int
    created: bool


class LogRead(Contract):
    session_id: Id
    from_seq: Annotated[int, Field(ge=1)] = 1


class LoggedEvent(Contract):
    seq: int
    kind: str
    body: bytes
    idem_key: str
    created_at: str


class LogReadReply(Contract):
    events: list[LoggedEvent]


class LogSessions(Contract):
    pass


class LoggedSession(Contract):
    session_id: str
    last_kind: str
    events: int
    settled: bytes | None = Field(
        default=None, description="the body of the 'settled' event ending the log (None: it ends otherwise)"
    )


class LogSessionsReply(Contract):
    sessions: list[LoggedSession]


class AssignmentMsg(Contract):
    robot_id: Id
    spec_id: Id
    task: TaskMsg
    style: StyleRef | None = Field(default=None, description="the robot type's style version it drives with")


FLEET_FORMAT = 1  # the fleet document's format version: a document without one is of format 1


class FleetDoc(Contract):
    """Which robot drives which task under which specification.

    ``format`` is the document's format version: one written by a newer prefleet (a higher
    format) is refused naming ``format`` before its fields are read, never read with the fields
    this prefleet does not know dropped or called unknown; one without it (stored before the
    field) is of format 1.
    """

    format: Annotated[int, Field(ge=1, le=FLEET_FORMAT, description="the document's format version")] = FLEET_FORMAT
    assignments: Annotated[list[AssignmentMsg], Field(max_length=10_000)] = Field(default_factory=list)

    @model_validator(mode="before")
    @classmethod
    def _known_format(cls, data: Any) -> Any:
        version = data.get("format", FLEET_FORMAT) if isinstance(data, dict) else FLEET_FORMAT
        if newer_format(version, FLEET_FORMAT):  # the field's own type and range refuse the rest
            raise Problem("format", str(unreadable_format("fleet document", version, FLEET_FORMAT)), version)
        return data


class FleetPut(Contract):
    name: Id
    doc: FleetDoc


class FleetGet(Contract):
    name: Id


class FleetGetReply(Contract):
    doc: FleetDoc


class Ok(Contract):
    ok: bool = True


class StoredRobotPath(Contract):
    """The last path sent to a robot, as stored: the message, when, what it was planned for
    (spec, version, task and cost: a path planned for the same again is not re-sent), and the
    learning session that sent it (None: the fleet's path or order to stop), and the robot type's
    driving style the path was planned on (None: the spec version's own lattice)."""

    path: RobotPathMsg
    published_at: float
    mark: Annotated[str, Field(max_length=400)]
    session: Id | None = None
    style: StyleRef | None = None


class RobotPathsPut(Contract):
    paths: Annotated[list[StoredRobotPath], Field(max_length=10_000)]


class RobotPathsGet(Contract):
    pass


class RobotPathsGetReply(Contract):
    paths: list[StoredRobotPath]


Style = Annotated[
    dict[str, Any], Field(description="a driving style as DrivingStyle.to_dict writes it (version 1, chapter 8)")
]


class StylePut(Contract):
    """A new style version of a robot type (validated by spec_store before it is written)."""

    robot_type: Id
    style: Style
    author: Name
    message: Text
    base_version: Version | None = Field(default=None, description="the latest version this one replaces, if any")


class StyleGet(Contract):
    robot_type: Id
    version: Version | None = None


class StyleList(Contract):
    robot_type: Id | None = None


def stale_style(robot_type: str, base_version: int, latest: int | None) -> str:
    """Why a ``base_version`` is refused: it is not the robot type's latest style version."""
    now = "it has no style yet" if latest is None else f"the latest style version is {latest}"
    return f"robot type {robot_type}: base_version {base_version} is not the latest; {now}"


class StyleVersionMsg(Contract):
    """One immutable style version of a robot type, with the figures a fleet manager reads first."""

    robot_type: str
    version: int
    parent: int | None
    author: str
    message: str
    created_at: str
    name: str
    weights: list[float] = Field(description="w_hat over (time, lon, lat), eq. 8.11")
    k: int
    connections: int = Field(description="connections of the control set (at most k per start)")
    t_error: float | None = Field(description="tau(E) of eq. 3.1; null for infinite")
    demonstrations: int
    style: Style | None = Field(default=None, description="the whole style (left out of lists)")


class StyleListReply(Contract):
    styles: list[StyleVersionMsg]
