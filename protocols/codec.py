"""MessagePack codec for envelopes. ``decode`` never raises: it returns an
``Envelope`` or a ``DecodeError`` that says what was wrong."""
from __future__ import annotations

from typing import Literal

import msgspec

from .messages import KINDS, SCHEMA_VERSION, Body, Envelope

ErrorReason = Literal[
    "not_bytes",        # the payload is not a byte string
    "malformed",        # not MessagePack, truncated, or not a map
    "wrong_version",    # the schema version is not ours
    "unknown_kind",     # the body's kind is not a message we know
    "missing_field",    # a required field is absent
    "out_of_range",     # a value outside its allowed range or set
    "wrong_type",       # a value of the wrong type
    "invalid",          # a value that breaks a rule across fields (e.g. code vs actor)
]


class DecodeError(msgspec.Struct, frozen=True):
    reason: ErrorReason
    detail: str

    def __str__(self) -> str:
        return f"{self.reason}: {self.detail}"


class _Version(msgspec.Struct):
    v: int


class _Kind(msgspec.Struct):
    kind: str


class _Head(msgspec.Struct):
    v: int
    body: msgspec.Raw


_encoder = msgspec.msgpack.Encoder()
_decoder = msgspec.msgpack.Decoder(Envelope)
_version_decoder = msgspec.msgpack.Decoder(_Version)
_head_decoder = msgspec.msgpack.Decoder(_Head)
_kind_decoder = msgspec.msgpack.Decoder(_Kind)


def encode(envelope: Envelope) -> bytes:
    return _encoder.encode(envelope)


def make(team: str, sender: str, seq: int, time: float, body: Body) -> Envelope:
    return Envelope(SCHEMA_VERSION, team, sender, seq, time, body)


def _classify(message: str) -> ErrorReason:
    if "missing required field" in message:
        return "missing_field"
    if any(w in message for w in (">=", "<=", "> ", "< ", "Invalid enum value", "length", "matching regex")):
        return "out_of_range"
    if message.startswith("Expected"):
        return "wrong_type"
    return "invalid"


def _diagnose(data: bytes) -> DecodeError:
    """Why a payload did not decode as an Envelope: version first, then kind, then fields."""
    try:
        version = _version_decoder.decode(data).v
    except msgspec.ValidationError as e:
        if "Expected `object`" in str(e) and " - at " not in str(e):
            return DecodeError("malformed", f"the payload is not a MessagePack map ({e})")
        return DecodeError(_classify(str(e)), f"envelope: {e}")
    except Exception as e:  # noqa: BLE001 - anything msgspec cannot parse is malformed
        return DecodeError("malformed", f"not a MessagePack envelope ({e})")
    if version != SCHEMA_VERSION:
        return DecodeError("wrong_version", f"schema version {version}, this peer speaks {SCHEMA_VERSION}")
    try:
        body = _head_decoder.decode(data).body
        kind = _kind_decoder.decode(body).kind
    except msgspec.ValidationError as e:
        return DecodeError(_classify(str(e)), f"body: {e}")
    except Exception as e:  # noqa: BLE001
        return DecodeError("malformed", f"body is not MessagePack ({e})")
    if kind not in KINDS:
        return DecodeError("unknown_kind", f"unknown message kind {kind!r}")
    try:
        _decoder.decode(data)
    except msgspec.ValidationError as e:
        return DecodeError(_classify(str(e)), f"{kind}: {e}")
    except Exception as e:  # noqa: BLE001
        return DecodeError("malformed", f"{kind}: {e}")
    return DecodeError("invalid", "the envelope did not decode")  # pragma: no cover


def decode(data: object) -> Envelope | DecodeError:
    """Bytes to a valid Envelope, or a DecodeError saying what was wrong. Never raises."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        return DecodeError("not_bytes", f"expected bytes, got {type(data).__name__}")
    try:
        return _decoder.decode(data)
    except Exception:  # noqa: BLE001 - the slow path below says why
        pass
    try:
        return _diagnose(bytes(data))
    except Exception as e:  # noqa: BLE001 - the promise is: never raise
        return DecodeError("malformed", repr(e))
