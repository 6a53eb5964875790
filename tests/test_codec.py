"""The envelope codec: every kind round-trips; any bytes decode to a message or a typed error."""
from __future__ import annotations

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocols import codec
from protocols.messages import KINDS, SCHEMA_VERSION, Envelope

from .samples import sample_bodies


def _envelope(body, seq: int = 5) -> Envelope:
    return codec.make("lab", "planner", seq, 12.5, body)


def test_samples_cover_every_kind():
    assert {msgspec.inspect.type_info(type(b)).tag for b in sample_bodies()} == set(KINDS)


@pytest.mark.parametrize("body", sample_bodies(), ids=lambda b: type(b).__name__)
def test_round_trip(body):
    env = _envelope(body)
    back = codec.decode(codec.encode(env))
    assert back == env
    assert back.kind == msgspec.inspect.type_info(type(body)).tag


def _mutated(**changes) -> bytes:
    raw = msgspec.msgpack.decode(codec.encode(_envelope(sample_bodies()[1])))
    for path, value in changes.items():
        target = raw
        *parents, leaf = path.split("__")
        for p in parents:
            target = target[p]
        if value is ...:
            del target[leaf]
        else:
            target[leaf] = value
    return msgspec.msgpack.encode(raw)


@pytest.mark.parametrize("changes, reason", [
    ({"v": SCHEMA_VERSION + 1}, "wrong_version"),
    ({"v": ...}, "missing_field"),
    ({"body__kind": "teleport"}, "unknown_kind"),
    ({"body__color": ...}, "missing_field"),
    ({"body__subtask": 0}, "out_of_range"),
    ({"body__color": "purple"}, "out_of_range"),
    ({"seq": -1}, "out_of_range"),
    ({"sender": "a/b"}, "out_of_range"),
    ({"body__subtask": "three"}, "wrong_type"),
    ({"body__code": "H2"}, "invalid"),  # AssignTask by the robot must be R2
])
def test_typed_errors(changes, reason):
    result = codec.decode(_mutated(**changes))
    assert isinstance(result, codec.DecodeError)
    assert result.reason == reason, result.detail


def test_not_bytes_and_garbage():
    assert codec.decode("text").reason == "not_bytes"
    assert codec.decode(b"").reason == "malformed"
    assert codec.decode(b"\xc1").reason == "malformed"
    assert codec.decode(msgspec.msgpack.encode([1, 2, 3])).reason == "malformed"


_VALID = [codec.encode(_envelope(b)) for b in sample_bodies()]


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=512))
def test_random_bytes_never_raise(data):
    result = codec.decode(data)
    assert isinstance(result, (Envelope, codec.DecodeError))


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(_VALID), st.data())
def test_truncated_payloads_are_errors(payload, data):
    cut = data.draw(st.integers(min_value=0, max_value=len(payload) - 1))
    result = codec.decode(payload[:cut])
    assert isinstance(result, codec.DecodeError)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(_VALID), st.data())
def test_flipped_bytes_never_raise(payload, data):
    i = data.draw(st.integers(min_value=0, max_value=len(payload) - 1))
    b = data.draw(st.integers(min_value=0, max_value=255))
    result = codec.decode(payload[:i] + bytes([b]) + payload[i + 1:])
    assert isinstance(result, (Envelope, codec.DecodeError))


_leaf = st.one_of(st.none(), st.booleans(), st.integers(-2**63, 2**64 - 1), st.floats(allow_nan=True),
                  st.text(max_size=20), st.binary(max_size=20))
_hostile_value = st.recursive(_leaf, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=12)


@settings(max_examples=400, deadline=None)
@given(st.fixed_dictionaries({"v": st.one_of(st.just(SCHEMA_VERSION), _leaf)},
                             optional={"team": _hostile_value, "sender": _hostile_value, "seq": _hostile_value,
                                       "time": _hostile_value,
                                       "body": st.one_of(_hostile_value, st.fixed_dictionaries(
                                           {"kind": st.sampled_from(sorted(KINDS))},
                                           optional={"actor": _hostile_value, "subtask": _hostile_value,
                                                     "color": _hostile_value, "tick": _hostile_value}))}))
def test_hostile_structures_are_typed_errors(raw):
    result = codec.decode(msgspec.msgpack.encode(raw))
    assert isinstance(result, (Envelope, codec.DecodeError))
    if isinstance(result, codec.DecodeError):
        assert result.reason in ("malformed", "wrong_version", "unknown_kind", "missing_field",
                                 "out_of_range", "wrong_type", "invalid")
