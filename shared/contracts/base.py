"""The generic part of every contract: the base model, numpy arrays, the msgpack codec, errors.

A contract is a frozen pydantic model (unknown fields refused, strict types). The same class
describes a bus payload and, in the gateway, an HTTP reply: pydantic gives the validation,
the msgpack form (``model_dump()``) and the JSON schema of the OpenAPI document.

On the bus a payload is a msgpack map ``{"v": 1, <fields>}``; numpy arrays travel as
``{"nd": dtype, "shape": [...], "data": bytes}`` (little-endian, dtypes from an allowlist)
and as plain lists in JSON. An error reply is ``{"v": 1, "error": {"code", "message",
"details"}}``; :func:`decode` raises it again as the error class the sender raised.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Annotated, Any, ClassVar, TypeVar

import msgpack
import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, BeforeValidator, ConfigDict, PlainSerializer, ValidationError, WithJsonSchema

from shared.errors import BadReply, Excerpt, Internal, InvalidInput, PrefleetError, rebuild

SCHEMA_VERSION = 1
MAX_PAYLOAD_BYTES = 64 * 2**20
DTYPES = ("<f8", "<i8", "<i4", "|i1", "|u1")
_ITEMSIZE = {d: np.dtype(d).itemsize for d in DTYPES}
ENVELOPE_FIELDS = ("payload", "v")
"""The fields an :class:`InvalidInput` of a payload's envelope names (not one msgpack map of this
schema version): what a garbled message gets, as opposed to a readable one with a wrong field."""
M = TypeVar("M", bound="Contract")


class Contract(BaseModel):
    """Base of every bus message and HTTP reply: frozen, strict, no unknown fields."""

    model_config = ConfigDict(
        frozen=True,
        extra="forbid",
        strict=True,
        arbitrary_types_allowed=True,
        ser_json_bytes="base64",
        ser_json_inf_nan="strings",
    )
    remember_dump: ClassVar[bool] = False
    """Whether :func:`dump` remembers this kind's documents (a message sent more than once)."""


class Problem(ValueError):
    """Raised by a validator of ours; pydantic adds the location, :func:`invalid_input` the rest."""

    def __init__(self, sub: str, expected: str, got: object = None) -> None:
        super().__init__(expected)
        self.sub, self.expected, self.got = sub, expected, got


# -- numpy arrays ---------------------------------------------------------------------------
def _wire_array(a: npt.NDArray[Any]) -> dict[str, Any] | list[Any]:
    arr = np.ascontiguousarray(a)
    arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False) if arr.dtype.itemsize > 1 else arr
    return {"nd": arr.dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}


def _array_validator(dtype: type[np.generic], ndim: int, max_size: int) -> Callable[[Any], npt.NDArray[Any]]:
    want = np.dtype(dtype)

    def check(v: Any) -> npt.NDArray[Any]:
        if isinstance(v, dict):
            if set(v) != {"nd", "shape", "data"}:
                raise Problem("", "an array {nd, shape, data}")
            shape, data = v["shape"], v["data"]
            if v["nd"] not in DTYPES:
                raise Problem("nd", "one of " + ", ".join(DTYPES), v["nd"])
            if not isinstance(shape, list) or not all(type(s) is int and s >= 0 for s in shape):
                raise Problem("shape", "a list of non-negative integers", shape)
            size = math.prod(shape)
            if size > max_size:
                raise Problem("shape", f"at most {max_size} elements", size)
            item = _ITEMSIZE[v["nd"]]
            if not isinstance(data, bytes) or len(data) != size * item:
                raise Problem("data", f"{size * item} bytes for shape {shape}")
            arr = np.frombuffer(data, dtype=v["nd"]).reshape(shape)
        elif isinstance(v, np.ndarray):
            arr = v
        elif isinstance(v, list | tuple):
            try:
                arr = np.asarray(v, dtype=want)
            except (ValueError, TypeError, OverflowError):
                raise Problem("", f"a {ndim}-dimensional array of numbers") from None
        else:
            raise Problem("", f"a {ndim}-dimensional array", type(v).__name__)
        if arr.size == 0 and arr.ndim < ndim:  # [] is an empty array of any rank: its reader counts it
            arr = arr.reshape((0,) * ndim)
        if arr.ndim != ndim:
            raise Problem("", f"{ndim} dimension(s)", arr.ndim)
        if arr.size > max_size:
            raise Problem("", f"at most {max_size} elements", arr.size)
        if arr.dtype != want:
            if want.kind in "iu" and arr.dtype.kind == "f":
                raise Problem("", f"integers ({want})", str(arr.dtype))
            arr = arr.astype(want)
        if arr.dtype.kind == "f" and not bool((arr > -np.inf).all()):  # False for NaN and -inf
            raise Problem("", "finite numbers (or +inf)")
        return arr

    return check


def _json_schema(kind: str, ndim: int) -> dict[str, Any]:
    schema: dict[str, Any] = {"type": kind}
    for _ in range(ndim):
        schema = {"type": "array", "items": schema}
    return schema


def array(dtype: type[np.generic], ndim: int = 1, max_size: int = 50_000_000) -> Any:
    """An ndarray field of ``dtype`` and ``ndim`` dimensions (msgpack bytes, JSON lists)."""
    kind = "integer" if np.dtype(dtype).kind in "iu" else "number"

    def serialize(a: npt.NDArray[Any], info: Any) -> Any:
        return a.tolist() if info.mode == "json" else _wire_array(a)

    return Annotated[
        Any,
        BeforeValidator(_array_validator(dtype, ndim, max_size)),
        PlainSerializer(serialize),
        WithJsonSchema(_json_schema(kind, ndim)),
    ]


Floats = array(np.float64, 1)
Floats2 = array(np.float64, 2)
Ints = array(np.int64, 1)
Ints2 = array(np.int64, 2)
Cells = array(np.int8, 2, max_size=64_000_000)


# -- validation errors ----------------------------------------------------------------------
def field_path(loc: tuple[int | str, ...]) -> str:
    """``("tasks", 0, "start", "x")`` -> ``tasks[0].start.x``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part:
            out += f".{part}" if out else str(part)
    return out or "request"


_EXPECTED: dict[str, Callable[[dict[str, Any]], str]] = {
    "missing": lambda c: "a value (required field)",
    "extra_forbidden": lambda c: "no such field",
    "int_type": lambda c: "an integer",
    "int_from_float": lambda c: "an integer",
    "float_type": lambda c: "a number",
    "finite_number": lambda c: "a finite number",
    "string_type": lambda c: "a string",
    "bool_type": lambda c: "true or false",
    "list_type": lambda c: "a list",
    "tuple_type": lambda c: "a list",
    "dict_type": lambda c: "a map",
    "model_type": lambda c: "a map",
    "model_attributes_type": lambda c: "a map",
    "dataclass_type": lambda c: "a map",
    "bytes_type": lambda c: "bytes",
    "greater_than_equal": lambda c: f"a number >= {c.get('ge')}",
    "greater_than": lambda c: f"a number > {c.get('gt')}",
    "less_than_equal": lambda c: f"a number <= {c.get('le')}",
    "less_than": lambda c: f"a number < {c.get('lt')}",
    "string_too_long": lambda c: f"a string of at most {c.get('max_length')} characters",
    "string_too_short": lambda c: f"a string of at least {c.get('min_length')} characters",
    "string_pattern_mismatch": lambda c: f"a string matching {c.get('pattern')}",
    "too_long": lambda c: f"at most {c.get('max_length')} items",
    "too_short": lambda c: f"at least {c.get('min_length')} items",
    "literal_error": lambda c: f"one of {c.get('expected')}",
    "enum": lambda c: f"one of {c.get('expected')}",
}


def invalid_input(exc: ValidationError, prefix: tuple[int | str, ...] = ()) -> InvalidInput:
    """The first problem of a pydantic validation error as one :class:`InvalidInput`."""
    errors = exc.errors(include_url=False)
    if not errors:
        return InvalidInput(field_path(prefix), "a valid value")
    return from_error(dict(errors[0]), prefix)


def from_error(first: dict[str, Any], prefix: tuple[int | str, ...] = ()) -> InvalidInput:
    """One pydantic error (a dict of ``loc``, ``type``, ``ctx``, ``input``) as :class:`InvalidInput`."""
    loc = (*prefix, *first.get("loc", ()))
    ctx = first.get("ctx") or {}
    inner = ctx.get("error")
    if isinstance(inner, Problem):  # raised by a validator of ours: keep its own wording
        return InvalidInput(field_path((*loc, inner.sub)), inner.expected, inner.got)
    kind = str(first.get("type", ""))
    make = _EXPECTED.get(kind)
    expected = make(ctx) if make else str(first.get("msg", "a valid value")).removeprefix("Input should be ")
    got = None if kind in ("missing", "extra_forbidden") else first.get("input")
    return InvalidInput(field_path(loc), expected, got)


def validate(model: type[M], doc: Any, prefix: tuple[int | str, ...] = ()) -> M:
    """``model`` from a decoded document; problems become one :class:`InvalidInput`."""
    try:
        return model.model_validate(doc)
    except ValidationError as exc:
        raise invalid_input(exc, prefix) from None


# -- the codec ------------------------------------------------------------------------------
def _pack_default(obj: object) -> object:
    if isinstance(obj, np.ndarray):
        return _wire_array(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


def pack(doc: dict[str, Any]) -> bytes:
    """A versioned msgpack payload from a plain document."""
    return msgpack.packb({"v": SCHEMA_VERSION, **doc}, default=_pack_default, use_bin_type=True)


_DUMPS: OrderedDict[int, tuple[Contract, dict[str, Any]]] = OrderedDict()
_DUMPS_LOCK = threading.Lock()
DUMPS_KEPT = 32
"""Documents of the last contracts dumped: a session's view goes out twice per answer (its
change notice and the reply) and is dumped once. Contracts are frozen, so a document stays
true to its message; each entry holds its message, so no other object can take its id."""


def dump(msg: Contract) -> dict[str, Any]:
    """The plain document of a contract; of a kind that says so (:attr:`Contract.remember_dump`)
    remembered for the last :data:`DUMPS_KEPT` (do not mutate it)."""
    if not msg.remember_dump:
        return msg.model_dump(mode="python", exclude_none=False)
    with _DUMPS_LOCK:
        hit = _DUMPS.get(id(msg))
        if hit is not None and hit[0] is msg:
            _DUMPS.move_to_end(id(msg))
            return hit[1]
    doc = msg.model_dump(mode="python", exclude_none=False)
    with _DUMPS_LOCK:
        _DUMPS[id(msg)] = (msg, doc)
        while len(_DUMPS) > DUMPS_KEPT:
            _DUMPS.popitem(last=False)
    return doc


def encode(msg: Contract, *, reuse: tuple[str, ...] = ()) -> bytes:
    """The msgpack payload of a contract; the contracts in fields ``reuse`` are dumped through
    :func:`dump` (a document already made for them is used again)."""
    if not reuse:
        return pack(dump(msg))
    doc = msg.model_dump(mode="python", exclude_none=False, exclude=set(reuse))
    for name in reuse:
        value = getattr(msg, name)
        doc[name] = dump(value) if isinstance(value, Contract) else value
    return pack(doc)


def encode_error(exc: BaseException) -> bytes:
    """The error reply for an exception (exceptions not of prefleet's become ``internal``)."""
    err = exc if isinstance(exc, PrefleetError) else Internal(f"{type(exc).__name__} in the service")
    details = {k: v for k, v in err.details().items() if v is not None}
    return pack({"error": {"code": err.code, "message": err.message, "details": details}})


def _document(data: bytes | None) -> dict[str, Any]:
    """The versioned msgpack map of a payload; whatever is wrong with it is one :class:`InvalidInput`
    of an envelope field (:data:`ENVELOPE_FIELDS`), never an exception of the msgpack library."""
    if data is None or len(data) == 0:
        raise InvalidInput("payload", "a msgpack map with a schema version")
    if len(data) > MAX_PAYLOAD_BYTES:
        raise InvalidInput("payload", f"at most {MAX_PAYLOAD_BYTES} bytes", len(data))
    try:
        doc = msgpack.unpackb(
            data, raw=False, strict_map_key=True, max_bin_len=MAX_PAYLOAD_BYTES, max_str_len=MAX_PAYLOAD_BYTES
        )
    except msgpack.exceptions.ExtraData as exc:  # one document and then more bytes
        n = len(getattr(exc, "extra", b""))  # the bytes after the document (not in the type stubs)
        more = Excerpt(f"{n} more byte{'s' if n != 1 else ''} after it")
        raise InvalidInput("payload", "one msgpack document", more) from None
    except msgpack.exceptions.StackError:  # a ValueError too: before the clause below
        raise InvalidInput("payload", "msgpack nested at most 512 deep") from None
    except Exception as exc:  # malformed, cut short, bad UTF-8, unhashable keys...
        raise InvalidInput("payload", "valid msgpack", Excerpt(type(exc).__name__)) from None
    if not isinstance(doc, dict):
        raise InvalidInput("payload", "a msgpack map")
    if doc.get("v") != SCHEMA_VERSION:
        raise InvalidInput("v", f"schema version {SCHEMA_VERSION}", doc.get("v"))
    return doc


def _raise_sent(doc: dict[str, Any]) -> None:
    """Raise the error an error reply carries, as the error class its sender raised."""
    err = doc.get("error")
    if err is not None:
        e = err if isinstance(err, dict) else {}
        raw = e.get("details")
        details: dict[str, Any] = raw if isinstance(raw, dict) else {}
        raise rebuild(str(e.get("code", "internal")), str(e.get("message", "remote error")), details)


def unpack(data: bytes | None) -> dict[str, Any]:
    """The document of a payload, envelope checked; an error reply raises the sender's error."""
    doc = _document(data)
    _raise_sent(doc)
    del doc["v"]
    return doc


def decode(data: bytes | None, model: type[M]) -> M:
    """A contract from its payload (error replies raise the sender's error)."""
    return validate(model, unpack(data))


def decode_reply(data: bytes | None, model: type[M], source: str) -> M:
    """A reply from ``source`` (``planner worker w1 (constraints)``) as ``model``.

    An error reply raises the error its sender raised; a reply that cannot be read (not one
    msgpack document, not of ``model``'s form) raises :class:`BadReply` naming ``source`` and
    what was wrong: not the caller's input, and the caller may send its request again.
    """
    try:
        doc = _document(data)
    except InvalidInput as exc:
        raise BadReply(source, exc) from None
    _raise_sent(doc)
    del doc["v"]
    try:
        return validate(model, doc)
    except InvalidInput as exc:
        raise BadReply(source, exc) from None
