"""ddspeer's generated IDL mirrors against an independent CDR encoder (no DDS involved).

For every type the peer speaks, random messages (odd lengths, special floats, extreme
integers) are serialized by cyclonedds (XCDR1, as the peer's writers do) and by rosbags'
CDR serializer from the same typestore definitions; the bytes after the 4-byte encapsulation
header must be equal (cyclonedds may add up to 3 bytes of trailing padding), and each side
decodes the other's bytes back to the same message. So the peer's wire format is the .msg
files' (msg/msg for corrmon_msgs, rosbags' Jazzy store for the standard types).
"""

from __future__ import annotations

import numpy as np
import pytest

import ddspeer
import msgkit

TYPES = [
    "corrmon_msgs/msg/AccelChunk",
    "corrmon_msgs/msg/TrackPosition",
    "corrmon_msgs/msg/CorrugationAlert",
    "corrmon_msgs/msg/SectionSpectrum",
    "diagnostic_msgs/msg/DiagnosticArray",
    "rmw_dds_common/msg/ParticipantEntitiesInfo",
    "rcl_interfaces/srv/GetParameters_Request",
    "rcl_interfaces/srv/GetParameters_Response",
    "rcl_interfaces/srv/ListParameters_Request",
    "rcl_interfaces/srv/ListParameters_Response",
]


def test_corrmon_types_are_the_msg_files():
    """The mirrors of corrmon_msgs have the fields of msg/msg, in order (as parsed there)."""
    ours = ddspeer.typestore()
    theirs = msgkit.make_typestore()
    for t in msgkit.CORRMON_TYPES:
        assert ours.fielddefs[t] == theirs.fielddefs[t], t
        assert list(ddspeer.idl_type(t).__annotations__) == [n for n, _ in theirs.fielddefs[t][1]]


def test_dds_names():
    assert ddspeer.idl_type("corrmon_msgs/msg/AccelChunk").__idl_typename__ == (
        "corrmon_msgs::msg::dds_::AccelChunk_"
    )
    assert ddspeer.dds_topic_name("/corrmon/alerts") == "rt/corrmon/alerts"
    assert ddspeer.service_topics("/corrmon", "get_parameters") == (
        "rq/corrmon/get_parametersRequest",
        "rr/corrmon/get_parametersReply",
    )
    # the Jazzy Gid: 16 bytes (ros2-client built with `jazzy`)
    assert ddspeer.typestore().fielddefs["rmw_dds_common/msg/Gid"][1][0][1][1][1] == 16


def _random(rng, typename, store):
    """msgkit's random message, with every fixed-size array (Gid) of its size."""
    _consts, fields = store.fielddefs[typename]
    msg = msgkit.random_message(rng, typename, store)
    for name, (kind, spec) in fields:
        if kind == msgkit.ARRAY:
            msg[name] = [msgkit._random_field(rng, spec[0], store) for _ in range(spec[1])]
        elif kind == msgkit.NAME:
            msg[name] = _random(rng, spec, store)
        elif kind == msgkit.SEQUENCE and spec[0][0] == msgkit.NAME:
            msg[name] = [_random(rng, spec[0][1], store) for _ in msg[name]]
    return msg


@pytest.mark.parametrize("typename", TYPES)
def test_cyclonedds_xcdr1_bytes_equal_rosbags_cdr(typename):
    store = ddspeer.typestore()
    rng = np.random.default_rng(18)
    cls = ddspeer.idl_type(typename)
    for _ in range(20):
        plain = _random(rng, typename, store)
        ours = ddspeer.to_idl(plain, typename).serialize(use_version_2=False)
        theirs = store.serialize_cdr(msgkit.to_rosbags(plain, typename, store), typename)
        assert ours[:2] == theirs[:2] == b"\x00\x01"  # CDR little endian (XCDR1)
        body_ours, body_theirs = bytes(ours[4:]), bytes(theirs[4:])
        assert body_ours[: len(body_theirs)] == body_theirs, typename
        assert len(body_ours) - len(body_theirs) <= 3 and not body_ours[len(body_theirs) :].strip(b"\0")
        # each decodes the other's bytes to the same message
        back = cls.deserialize(bytes(theirs))
        assert msgkit.canonical(ddspeer.to_plain(back, typename), typename, store) == (
            msgkit.canonical(plain, typename, store)
        )
        again = store.deserialize_cdr(bytes(ours), typename)
        assert msgkit.canonical(again, typename, store) == msgkit.canonical(plain, typename, store)
