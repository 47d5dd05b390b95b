"""An independent DDS peer of the live node: Eclipse Cyclone DDS (Python `cyclonedds`), no
ros2-client, no RustDDS, no corrmon code.

- IDL mirrors of the messages the node speaks, *generated* from message definitions so that
  they cannot drift from them: corrmon_msgs from the `.msg` files of msg/msg (parsed by
  rosbags), the standard types (std_msgs/Header, builtin_interfaces/Time, diagnostic_msgs,
  rmw_dds_common's ParticipantEntitiesInfo, rcl_interfaces' ParameterValue) from rosbags'
  ROS 2 Jazzy store, and the two services used (rcl_interfaces GetParameters, ListParameters)
  from their `.srv` texts below. ROS 2 → DDS names as rmw does it: type
  `pkg/msg/Name` is `pkg::msg::dds_::Name_`, topic `/a/b` is `rt/a/b`, service `/n/s` is
  `rq/n/sRequest` + `rr/n/sReply`.
- XCDR1 (plain CDR) data representation only, as rmw_cyclonedds does and RustDDS requires.
- QoS helpers, wait-for-match helpers and a parameter-service client for ros2-client's
  'Enhanced' service mapping (request and reply payloads carry no request header).

Every participant this module makes must run inside `tests/netns.sh`.
"""

from __future__ import annotations

import math
import time
from functools import lru_cache
from pathlib import Path

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct, make_idl_struct
import cyclonedds.idl.types as t
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parents[2]
MSG_DIR = REPO / "msg" / "msg"
PACKAGE = "corrmon_msgs"

# rcl_interfaces/srv/GetParameters.srv and ListParameters.srv (ROS 2 Jazzy), request and
# response halves as messages; the field order is the wire order.
SRV_TEXTS = {
    "rcl_interfaces/srv/GetParameters_Request": "string[] names\n",
    "rcl_interfaces/srv/GetParameters_Response": "rcl_interfaces/ParameterValue[] values\n",
    "rcl_interfaces/srv/ListParameters_Request": (
        "uint64 DEPTH_RECURSIVE=0\nstring[] prefixes\nuint64 depth\n"
    ),
    "rcl_interfaces/srv/ListParameters_Response": "rcl_interfaces/ListParametersResult result\n",
    # foxglove_msgs/msg/GeoJSON (ros_foxglove_msgs/ros2/GeoJSON.msg of foxglove/schemas)
    "foxglove_msgs/msg/GeoJSON": "string geojson\n",
}

# rcl_interfaces/msg/ParameterType
PARAMETER_NOT_SET, PARAMETER_BOOL, PARAMETER_INTEGER, PARAMETER_DOUBLE, PARAMETER_STRING = range(5)

# diagnostic_msgs/msg/DiagnosticStatus levels
DIAG_OK, DIAG_WARN, DIAG_ERROR, DIAG_STALE = 0, 1, 2, 3

# Nodetype values of rosbags.typesys (BASE=1, NAME=2, ARRAY=3, SEQUENCE=4).
BASE, NAME, ARRAY, SEQUENCE = 1, 2, 3, 4

# ROS 2 base types -> IDL (rosidl: `byte` is octet, `char` is uint8).
_BASE_IDL = {
    "bool": bool,
    "byte": t.byte,
    "char": t.uint8,
    "int8": t.int8,
    "uint8": t.uint8,
    "int16": t.int16,
    "uint16": t.uint16,
    "int32": t.int32,
    "uint32": t.uint32,
    "int64": t.int64,
    "uint64": t.uint64,
    "float32": t.float32,
    "float64": t.float64,
    "string": str,
}


@lru_cache(maxsize=1)
def typestore():
    """rosbags' ROS 2 Jazzy store (the distribution the node is built for: 16-byte Gids) plus
    corrmon_msgs parsed from msg/msg and the service halves and other types of SRV_TEXTS."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for p in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(p.read_text(encoding="utf-8"), f"{PACKAGE}/msg/{p.stem}"))
    for name, text in SRV_TEXTS.items():
        # rosbags files every parsed definition under a `msg` kind: one definition each here
        (fielddefs,) = get_types_from_msg(text, name).values()
        types[name] = fielddefs
    store.register(types)
    return store


def dds_type_name(ros_type: str) -> str:
    """`pkg/msg/Name` -> `pkg::msg::dds_::Name_` (rmw's DDS spelling; services likewise)."""
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def dds_topic_name(ros_topic: str) -> str:
    """An absolute ROS 2 topic `/a/b` -> DDS topic `rt/a/b`."""
    assert ros_topic.startswith("/"), ros_topic
    return "rt" + ros_topic


def _idl_field(node):
    kind, spec = node
    if kind == BASE:
        return _BASE_IDL[spec[0]]
    if kind == NAME:
        return idl_type(spec)
    inner, size = spec
    if kind == ARRAY:
        return t.array[_idl_field(inner), size]
    # bounded and unbounded sequences have the same wire form
    return t.sequence[_idl_field(inner)]


@lru_cache(maxsize=None)
def idl_type(ros_type: str) -> type[IdlStruct]:
    """The cyclonedds IdlStruct (a dataclass, final extensibility: XCDR1) of `ros_type`,
    built from its field definitions, nested types included."""
    _consts, fields = typestore().fielddefs[ros_type]
    assert fields, f"{ros_type} has no fields"
    return make_idl_struct(
        ros_type.split("/")[-1],
        dds_type_name(ros_type),
        {name: _idl_field(node) for name, node in fields},
    )


def constants(ros_type: str) -> dict[str, int]:
    """The constants of `ros_type` (e.g. CorrugationAlert's LEVEL_NONE)."""
    return {name: value for name, _typ, value in typestore().fielddefs[ros_type][0]}


def _get(obj, name):
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def _convert(value, node):
    kind, spec = node
    if kind == BASE:
        base = spec[0]
        if base in ("float32", "float64"):
            return float(value)
        if base == "bool":
            return bool(value)
        if base == "string":
            return str(value)
        return int(value)
    if kind == NAME:
        return to_idl(value, spec)
    inner, _size = spec
    if inner[0] == BASE and inner[1][0] in ("char", "uint8") and kind == ARRAY:
        return bytes(value)
    return [_convert(v, inner) for v in value]


def to_idl(obj, ros_type: str):
    """A message given as a dict or as an object with the fields as attributes (mcap_ros2's
    decoded messages) -> the IdlStruct instance of `ros_type`."""
    _consts, fields = typestore().fielddefs[ros_type]
    return idl_type(ros_type)(**{n: _convert(_get(obj, n), node) for n, node in fields})


def _plain(value, node):
    kind, spec = node
    if kind == BASE:
        return value
    if kind == NAME:
        return to_plain(value, spec)
    inner, _size = spec
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    return [_plain(v, inner) for v in value]


def to_plain(obj, ros_type: str) -> dict:
    """An IdlStruct instance (or any object with the fields) -> nested dicts and lists."""
    _consts, fields = typestore().fielddefs[ros_type]
    return {n: _plain(_get(obj, n), node) for n, node in fields}


def json_like(value):
    """What serde_json writes for a plain value: a non-finite float is null."""
    if isinstance(value, dict):
        return {k: json_like(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_like(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# ---------------------------------------------------------------- QoS


def qos(
    reliable: bool = True,
    transient_local: bool = False,
    depth: int | None = None,
    max_blocking_s: float = 1.0,
) -> Qos:
    """Reliability, durability and history (`depth` None: keep all), XCDR1 only."""
    return Qos(
        (
            Policy.Reliability.Reliable(max_blocking_time=duration(seconds=max_blocking_s))
            if reliable
            else Policy.Reliability.BestEffort
        ),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepAll if depth is None else Policy.History.KeepLast(depth=depth),
        Policy.ResourceLimits(max_samples=-1, max_instances=-1, max_samples_per_instance=-1),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def participant(domain_id: int) -> DomainParticipant:
    return DomainParticipant(domain_id)


def writer(dp, ros_topic: str, ros_type: str, q: Qos, dds_name: str | None = None) -> DataWriter:
    topic = Topic(dp, dds_name or dds_topic_name(ros_topic), idl_type(ros_type), qos=q)
    return DataWriter(dp, topic, qos=q)


def reader(dp, ros_topic: str, ros_type: str, q: Qos, dds_name: str | None = None) -> DataReader:
    topic = Topic(dp, dds_name or dds_topic_name(ros_topic), idl_type(ros_type), qos=q)
    return DataReader(dp, topic, qos=q)


# ---------------------------------------------------------------- waiting


def wait_until(pred, timeout_s: float, period_s: float = 0.05) -> bool:
    """Polls `pred` until it is true (True) or `timeout_s` passed (False)."""
    end = time.monotonic() + timeout_s
    while True:
        if pred():
            return True
        if time.monotonic() >= end:
            return False
        time.sleep(period_s)


def wait_matched_subscriptions(w: DataWriter, n: int = 1, timeout_s: float = 30.0) -> bool:
    """True once writer `w` has at least `n` matched (QoS-compatible) remote readers."""
    return wait_until(lambda: len(w.get_matched_subscriptions()) >= n, timeout_s)


def wait_matched_publications(r: DataReader, n: int = 1, timeout_s: float = 30.0) -> bool:
    """True once reader `r` has at least `n` matched (QoS-compatible) remote writers."""
    return wait_until(lambda: len(r.get_matched_publications()) >= n, timeout_s)


def take_all(r: DataReader) -> list:
    """Every valid sample `r` holds now (non-blocking), oldest first; each keeps its
    `sample_info` (source_timestamp: the writer's clock, ns since the epoch)."""
    out = []
    while True:
        got = r.take(N=256)
        out += [s for s in got if s.sample_info.valid_data]
        if len(got) < 256:
            return out


# ---------------------------------------------------------------- parameter services


def service_topics(node_fqn: str, service: str) -> tuple[str, str]:
    """DDS request and reply topics of service `service` of node `node_fqn` (e.g. `/corrmon`)."""
    base = node_fqn.rstrip("/") + "/" + service
    return "rq" + base + "Request", "rr" + base + "Reply"


class ServiceClient:
    """A client of one ROS 2 service over plain DDS, in ros2-client's 'Enhanced' mapping:
    the request payload is the bare request struct (the server falls back to the request's
    own writer GUID and sequence number as the request id) and the reply is the bare
    response struct (its related_sample_identity inline QoS is not needed here: this client
    has one call in flight and the reply topic has one server)."""

    def __init__(self, dp, node_fqn: str, service: str, srv_type: str):
        rq, rr = service_topics(node_fqn, service)
        # the server side: reliable, volatile, keep last 1 (ros2-client's service QoS)
        q = qos(reliable=True, transient_local=False, depth=10)
        self.request_type = f"{srv_type}_Request"
        self.response_type = f"{srv_type}_Response"
        self.writer = writer(dp, "", self.request_type, q, dds_name=rq)
        self.reader = reader(dp, "", self.response_type, q, dds_name=rr)
        self.names = (rq, rr)

    def wait_for_service(self, timeout_s: float = 30.0) -> bool:
        # Both directions matched: the request is volatile, so one written before the server's
        # reader matched would be lost, and so would a reply before ours matched.
        return wait_matched_subscriptions(self.writer, 1, timeout_s) and wait_matched_publications(
            self.reader, 1, timeout_s
        )

    def call(self, request: dict, timeout_s: float = 10.0):
        """Writes `request` (a dict of the request's fields) and returns the first response
        (an IdlStruct), or None after `timeout_s`."""
        take_all(self.reader)  # nothing stale
        self.writer.write(to_idl(request, self.request_type))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            got = take_all(self.reader)
            if got:
                return got[0]
            time.sleep(0.02)
        return None
