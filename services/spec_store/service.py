"""spec_store on the bus: each operation takes its typed request, calls the repository, replies.

Specifications and lattices are validated against their map (and :mod:`shared.limits`) before
anything is written; every new version is announced on
``prefleet/@v1/<site>/spec/<spec_id>/<version>``. Every write knows its authenticated caller.
"""

from __future__ import annotations

import functools
import logging
import sqlite3
from collections.abc import Callable
from typing import Any

import zenoh
from prometheus_client import CollectorRegistry, Counter
from pydantic import ValidationError

from services.bus.rpc import author_of
from services.spec_store.repository import SpecRepository, SpecVersion
from services.spec_store.styles import StyleVersion
from shared import keys
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.base import Contract, decode, encode, invalid_input
from shared.contracts.common import GridMsg, LatticeSettings, PointOfInterestMsg
from shared.contracts.events import SpecAnnouncement
from shared.control_sets.style import DrivingStyle
from shared.errors import InvalidInput, NotFound, Unavailable
from shared.lattice.config import LatticeConfig
from shared.limits import DEFAULT_LIMITS, Limits, at_most
from shared.maps.grid import PointOfInterest
from shared.rules.diff import carried_weights, diff_specs
from shared.rules.geojson import spec_from_geojson
from shared.rules.model import Spec

log = logging.getLogger(__name__)
# what a database that cannot be written now raises (sqlite3's error names): the disk is full,
# the file or folder read-only, the disk failing, another process holding the file
STORAGE_ERRORS = ("SQLITE_FULL", "SQLITE_READONLY", "SQLITE_IOERR", "SQLITE_BUSY", "SQLITE_LOCKED", "SQLITE_CANTOPEN")
STORAGE_RETRY_S = 5.0


def version_msg(v: SpecVersion) -> st.SpecVersionMsg:
    return st.SpecVersionMsg(
        spec_id=v.spec_id,
        version=v.version,
        parent=v.parent,
        map_hash=v.map_hash,
        author=v.author,
        message=v.message,
        created_at=v.created_at,
        geojson=v.geojson,
        weights=list(v.weights) if v.weights is not None else None,
        lattice=LatticeSettings.model_validate(v.lattice, strict=False),
    )


def checked_lattice(settings: LatticeSettings) -> dict[str, Any]:
    """The settings as stored, after the core configuration accepted them."""
    settings.config()
    return settings.model_dump(mode="json")


class SpecStoreService:
    """The request handlers of spec_store for one site."""

    def __init__(
        self,
        repo: SpecRepository,
        session: zenoh.Session,
        site: str,
        registry: CollectorRegistry | None = None,
        limits: Limits = DEFAULT_LIMITS,
    ) -> None:
        self.repo = repo
        self.limits = limits
        self.session = session
        self.site = site
        self._written = (
            Counter("prefleet_spec_versions_written", "Specification versions written", registry=registry)
            if registry
            else None
        )

    def handlers(self) -> dict[ops.Op[Any, Any], Callable[..., Contract]]:
        return {op: self._storage_unavailable(op, fn) for op, fn in self._handlers().items()}

    def _storage_unavailable(self, op: ops.Op[Any, Any], fn: Callable[..., Contract]) -> Callable[..., Contract]:
        """A database that cannot be written now (disk full, read-only, I/O error, locked) is
        :class:`Unavailable` with one line in the log, not an internal error and a traceback: the
        write was rolled back, and the same request succeeds once the disk has room again."""

        @functools.wraps(fn)
        def handle(*args: Any) -> Contract:
            try:
                return fn(*args)
            except sqlite3.OperationalError as exc:
                if not str(getattr(exc, "sqlite_errorname", "")).startswith(STORAGE_ERRORS):
                    raise
                where = getattr(self.repo, "path", "the database")
                log.error("spec_store: %s: cannot use %s: %s (nothing was written)", op.name, where, exc)
                raise Unavailable(f"spec_store's database ({exc})", STORAGE_RETRY_S) from None

        return handle

    def _handlers(self) -> dict[ops.Op[Any, Any], Callable[..., Contract]]:
        return {
            ops.MAP_PUT: self.map_put,
            ops.MAP_GET: self.map_get,
            ops.MAP_POIS: self.map_pois,
            ops.SPEC_CREATE: self.spec_create,
            ops.SPEC_UPDATE: self.spec_update,
            ops.SPEC_GET: self.spec_get,
            ops.SPEC_LIST: self.spec_list,
            ops.SPEC_DIFF: self.spec_diff,
            ops.SPEC_REVERT: self.spec_revert,
            ops.LOG_APPEND: self.log_append,
            ops.LOG_READ: self.log_read,
            ops.LOG_SESSIONS: self.log_sessions,
            ops.FLEET_PUT: self.fleet_put,
            ops.FLEET_GET: self.fleet_get,
            ops.ROBOT_PATHS_PUT: self.robot_paths_put,
            ops.ROBOT_PATHS_GET: self.robot_paths_get,
            ops.STYLE_PUT: self.style_put,
            ops.STYLE_GET: self.style_get,
            ops.STYLE_LIST: self.style_list,
        }

    def _announce(self, v: SpecVersion) -> st.SpecVersionMsg:
        note = SpecAnnouncement(spec_id=v.spec_id, version=v.version, map_hash=v.map_hash, author=v.author)
        self.session.put(keys.spec_version(self.site, v.spec_id, v.version), encode(note))
        if self._written is not None:
            self._written.inc()
        return version_msg(v)

    def _validated(self, map_hash: str, geojson: dict[str, Any]) -> Spec:
        grid = self.repo.get_map(map_hash)
        return spec_from_geojson(geojson, bounds=grid.bounds, limits=self.limits)

    def map_put(self, req: st.MapPut, caller: str) -> st.MapPutReply:
        at_most("map.cells", "cells", req.map.cells.size, self.limits.map_cells)
        grid = req.map.grid()
        lattice = checked_lattice(req.lattice) if req.lattice is not None else None
        if lattice is None and not self._has_map(grid.content_hash()):
            lattice = LatticeSettings.of(LatticeConfig()).model_dump(mode="json")
        m = self.repo.put_map(grid, lattice)
        return st.MapPutReply(
            map_hash=m.map_hash,
            created=m.created,
            lattice=LatticeSettings.model_validate(m.lattice, strict=False),
            name=m.name,
            pois=[PointOfInterestMsg(name=p.name, x=p.x, y=p.y, kind=p.kind) for p in m.pois],
        )

    def _has_map(self, map_hash: str) -> bool:
        try:
            self.repo.map_lattice(map_hash)
        except NotFound:
            return False
        return True

    def map_get(self, req: st.MapGet) -> st.MapGetReply:
        grid = self.repo.get_map(req.map_hash)
        lattice = LatticeSettings.model_validate(self.repo.map_lattice(req.map_hash), strict=False)
        return st.MapGetReply(map=GridMsg.of(grid), lattice=lattice)

    def map_pois(self, req: st.MapPoisPut, caller: str) -> st.MapPoisReply:
        """Replace a map's points of interest: distinct names, each on the map."""
        xmin, ymin, xmax, ymax = self.repo.get_map(req.map_hash).bounds
        seen: set[str] = set()
        for i, p in enumerate(req.pois):
            if p.name in seen:
                raise InvalidInput(f"pois[{i}].name", "a name no other point of interest of the map has", p.name)
            seen.add(p.name)
            if not (xmin <= p.x <= xmax and ymin <= p.y <= ymax):
                where = f"x in [{xmin:g}, {xmax:g}] and y in [{ymin:g}, {ymax:g}] (on the map)"
                raise InvalidInput(f"pois[{i}]", where, [p.x, p.y])
        stored = self.repo.set_pois(req.map_hash, [PointOfInterest(p.name, p.x, p.y, p.kind) for p in req.pois])
        pois = [PointOfInterestMsg(name=p.name, x=p.x, y=p.y, kind=p.kind) for p in stored]
        return st.MapPoisReply(map_hash=req.map_hash, pois=pois)

    def spec_create(self, req: st.SpecCreate, caller: str) -> st.SpecVersionMsg:
        self._validated(req.map_hash, req.geojson)
        lattice = checked_lattice(req.lattice) if req.lattice is not None else self.repo.map_lattice(req.map_hash)
        v = self.repo.create_spec(
            req.spec_id,
            map_hash=req.map_hash,
            geojson=req.geojson,
            author=author_of(req.author, caller),
            message=req.message,
            lattice=lattice,
        )
        return self._announce(v)

    def spec_update(self, req: st.SpecUpdate, caller: str) -> st.SpecVersionMsg:
        """A new version; one written without weights (an edit, a proposal, a modification) keeps
        the learned weights of the rules it does not change (:func:`shared.rules.diff.carried_weights`)."""
        current = self.repo.get_spec(req.spec_id)
        spec = self._validated(current.map_hash, req.geojson)
        weights: tuple[float | None, ...] | None = tuple(req.weights) if req.weights is not None else None
        if req.weights is None and current.version == req.base_version:  # else add_version refuses it
            weights = carried_weights(spec_from_geojson(current.geojson), spec, current.weights)
        v = self.repo.add_version(
            req.spec_id,
            base_version=req.base_version,
            geojson=req.geojson,
            author=author_of(req.author, caller),
            message=req.message,
            weights=weights,
            lattice=checked_lattice(req.lattice) if req.lattice is not None else None,
        )
        return self._announce(v)

    def spec_get(self, req: st.SpecGet) -> st.SpecVersionMsg:
        return version_msg(self.repo.get_spec(req.spec_id, req.version))

    def spec_list(self, req: st.SpecList) -> st.SpecListReply:
        items = self.repo.list_versions(req.spec_id, req.after, req.limit) if req.spec_id else self.repo.list_specs()
        return st.SpecListReply(versions=[version_msg(v) for v in items])

    def spec_diff(self, req: st.SpecDiff) -> st.SpecDiffReply:
        va, vb = self.repo.get_spec(req.spec_id, req.a), self.repo.get_spec(req.spec_id, req.b)
        d = diff_specs(spec_from_geojson(va.geojson), spec_from_geojson(vb.geojson), va.weights, vb.weights)
        weights = [
            st.WeightChange(constraint=w.label, rule_id=w.rule_id, rule_name=w.rule_name, old=w.old, new=w.new)
            for w in d.weights
        ]
        return st.SpecDiffReply(added=list(d.added), removed=list(d.removed), changed=list(d.changed), weights=weights)

    def spec_revert(self, req: st.SpecRevert, caller: str) -> st.SpecVersionMsg:
        target = self.repo.get_spec(req.spec_id, req.to_version)
        latest = self.repo.get_spec(req.spec_id)
        v = self.repo.add_version(
            req.spec_id,
            base_version=latest.version,
            geojson=target.geojson,
            author=author_of(req.author, caller),
            message=req.message or f"revert to version {target.version}",
            weights=target.weights,
            lattice=target.lattice,
        )
        return self._announce(v)

    def log_append(self, req: st.LogAppend, caller: str) -> st.LogAppendReply:
        seq, created = self.repo.append_event(req.session_id, req.idem_key, req.kind, req.body)
        return st.LogAppendReply(seq=seq, created=created)

    def log_read(self, req: st.LogRead) -> st.LogReadReply:
        events = self.repo.read_events(req.session_id, req.from_seq)
        return st.LogReadReply(
            events=[
                st.LoggedEvent(seq=e.seq, kind=e.kind, body=e.body, idem_key=e.idem_key, created_at=e.created_at)
                for e in events
            ]
        )

    def log_sessions(self, req: st.LogSessions) -> st.LogSessionsReply:
        return st.LogSessionsReply(
            sessions=[
                st.LoggedSession(session_id=s, last_kind=k, events=n, settled=b) for s, k, n, b in self.repo.sessions()
            ]
        )

    def fleet_put(self, req: st.FleetPut, caller: str) -> st.Ok:
        self.repo.put_fleet(req.name, req.doc.model_dump(mode="json"))
        return st.Ok()

    def robot_paths_put(self, req: st.RobotPathsPut, caller: str) -> st.Ok:
        self.repo.put_robot_paths([(p.path.robot_id, p.published_at, encode(p)) for p in req.paths])
        return st.Ok()

    def robot_paths_get(self, req: st.RobotPathsGet) -> st.RobotPathsGetReply:
        return st.RobotPathsGetReply(paths=[decode(b, st.StoredRobotPath) for b in self.repo.robot_paths()])

    def fleet_get(self, req: st.FleetGet) -> st.FleetGetReply:
        """The stored fleet document; one a newer prefleet wrote (a higher ``format``) is refused
        naming ``fleet.format`` and the formats this one reads, not an internal error."""
        try:
            doc = st.FleetDoc.model_validate(self.repo.get_fleet(req.name), strict=False)
        except ValidationError as exc:
            raise invalid_input(exc, ("fleet",)) from None
        return st.FleetGetReply(doc=doc)

    # -- robot types' driving styles ---------------------------------------------------------
    def style_put(self, req: st.StylePut, caller: str) -> st.StyleVersionMsg:
        """Validate the style (every field, :meth:`DrivingStyle.from_dict`) and store it canonically."""
        style = DrivingStyle.from_dict(req.style)
        v = self.repo.put_style(
            req.robot_type,
            style.to_dict(),
            author=author_of(req.author, caller),
            message=req.message,
            base_version=req.base_version,
        )
        return style_msg(v, full=True)

    def style_get(self, req: st.StyleGet) -> st.StyleVersionMsg:
        return style_msg(self.repo.get_style(req.robot_type, req.version), full=True)

    def style_list(self, req: st.StyleList) -> st.StyleListReply:
        return st.StyleListReply(styles=[style_msg(v, full=False) for v in self.repo.list_styles(req.robot_type)])


def style_msg(v: StyleVersion, *, full: bool) -> st.StyleVersionMsg:
    doc = v.style
    return st.StyleVersionMsg(
        robot_type=v.robot_type,
        version=v.version,
        parent=v.parent,
        author=v.author,
        message=v.message,
        created_at=v.created_at,
        name=doc["name"],
        weights=[float(w) for w in doc["weights"]],
        k=int(doc["k"]),
        connections=len(doc["connections"]),
        t_error=doc["t_error"],
        demonstrations=len(doc["demonstrations"]),
        style=doc if full else None,
    )
