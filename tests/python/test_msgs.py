"""The interface package `corrmon_msgs` against ROS 2's own IDL tools and against src/msg.rs.

Three independent views of each message type must agree:
1. Debian's ROS 2 IDL tools (`rosidl_adapter` parses the .msg file, converts it to .idl the way
   `rosidl_generate_interfaces` does, and `rosidl_parser` parses that .idl);
2. the Rust structs of src/msg.rs, read with a regular expression;
3. rosbags' parser of the same .msg texts (used by the CDR tests).
The CDR tests encode canonical samples printed by examples/msg_samples.rs with rosbags and with
mcap_ros2 and require byte equality, and feed rosbags-made bytes back to the Rust decoder.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import get_types_from_msg

import msgkit
from msgkit import MSG_DIR, PACKAGE, REPO

from rosidl_adapter.parser import parse_message_file
from rosidl_parser import definition as idl
from rosidl_parser.parser import parse_idl_file

MSG_FILES = sorted(MSG_DIR.glob("*.msg"))
MSG_RS = REPO / "src" / "msg.rs"

# Rust type -> .msg type, as src/msg.rs mirrors them.
RUST_TO_MSG = {
    "bool": "bool",
    "u8": "uint8",
    "i8": "int8",
    "u16": "uint16",
    "i16": "int16",
    "u32": "uint32",
    "i32": "int32",
    "u64": "uint64",
    "i64": "int64",
    "f32": "float32",
    "f64": "float64",
    "String": "string",
    "Header": "std_msgs/Header",
    "Time": "builtin_interfaces/Time",
    "KeyValue": "diagnostic_msgs/KeyValue",
    "DiagnosticStatus": "diagnostic_msgs/DiagnosticStatus",
}

# .msg aliases that ROS 2 maps onto the same wire type.
MSG_ALIASES = {"byte": "uint8", "char": "uint8"}


def test_there_are_message_files():
    assert [p.name for p in MSG_FILES] == [
        "AccelChunk.msg",
        "CorrugationAlert.msg",
        "SectionSpectrum.msg",
        "SpectrumPlot.msg",
        "TrackPosition.msg",
    ]


# ---------------------------------------------------------------- Rust view


def rust_structs(text: str) -> dict[str, list[tuple[str, str]]]:
    """``{struct name: [(field, .msg type)]}`` for every `pub struct` of src/msg.rs."""
    structs = {}
    for m in re.finditer(r"pub struct (\w+) \{(.*?)\n\}", text, re.S):
        fields = []
        for fm in re.finditer(r"^\s*pub (\w+): ([^,\n]+),", m.group(2), re.M):
            rust_type = fm.group(2).strip()
            vec = re.fullmatch(r"Vec<(\w+)>", rust_type)
            if vec:
                fields.append((fm.group(1), RUST_TO_MSG[vec.group(1)] + "[]"))
            else:
                fields.append((fm.group(1), RUST_TO_MSG[rust_type]))
        structs[m.group(1)] = fields
    return structs


def rust_constants(text: str) -> dict[str, dict[str, tuple[str, int]]]:
    """``{struct name: {CONST: (.msg type, value)}}`` from the `impl Struct { pub const .. }`
    blocks of src/msg.rs."""
    consts: dict[str, dict[str, tuple[str, int]]] = {}
    for m in re.finditer(r"^impl (\w+) \{(.*?)^\}", text, re.S | re.M):
        for cm in re.finditer(r"pub const (\w+): (\w+) = (\d+);", m.group(2)):
            consts.setdefault(m.group(1), {})[cm.group(1)] = (
                RUST_TO_MSG[cm.group(2)],
                int(cm.group(3)),
            )
    return consts


RUST_STRUCTS = rust_structs(MSG_RS.read_text(encoding="utf-8"))
RUST_CONSTS = rust_constants(MSG_RS.read_text(encoding="utf-8"))


def test_rust_regex_sees_every_struct():
    # guards the regex itself: a silent miss would make the comparisons below vacuous
    assert set(RUST_STRUCTS) == {
        "Time",
        "Header",
        "AccelChunk",
        "TrackPosition",
        "CorrugationAlert",
        "SectionSpectrum",
        "SpectrumPlot",
        "GeoJson",
        "KeyValue",
        "DiagnosticStatus",
        "DiagnosticArray",
    }
    assert all(RUST_STRUCTS.values())
    # foxglove_msgs/msg/GeoJSON (ros_foxglove_msgs/ros2/GeoJSON.msg of foxglove/schemas): one
    # field, `string geojson`
    assert RUST_STRUCTS["GeoJson"] == [("geojson", "string")]
    assert RUST_STRUCTS["Header"] == [("stamp", "builtin_interfaces/Time"), ("frame_id", "string")]


# ---------------------------------------------------------------- ROS 2 IDL tools view


def adapter_fields(spec) -> list[tuple[str, str]]:
    """(name, type) of a rosidl_adapter MessageSpecification, types spelled as in .msg."""
    out = []
    for f in spec.fields:
        t = f.type
        base = f"{t.pkg_name}/{t.type}" if t.pkg_name else MSG_ALIASES.get(t.type, t.type)
        if t.is_array:
            assert (
                not t.array_size and not t.is_upper_bound
            ), f"{f.name}: only unbounded arrays are used"
            base += "[]"
        out.append((f.name, base))
    return out


IDL_BASIC = {
    "boolean": "bool",
    "octet": "uint8",
    "int8": "int8",
    "uint8": "uint8",
    "int16": "int16",
    "uint16": "uint16",
    "int32": "int32",
    "uint32": "uint32",
    "int64": "int64",
    "uint64": "uint64",
    "float": "float32",
    "double": "float64",
}


def idl_type_name(t) -> str:
    if isinstance(t, idl.UnboundedSequence):
        return idl_type_name(t.value_type) + "[]"
    if isinstance(t, idl.UnboundedString):
        return "string"
    if isinstance(t, idl.BasicType):
        return IDL_BASIC[t.typename]
    if isinstance(t, idl.NamespacedType):
        # e.g. ('std_msgs', 'msg') + 'Header' -> std_msgs/Header
        return f"{t.namespaces[0]}/{t.name}"
    raise AssertionError(f"unexpected IDL type {t!r}")


@pytest.fixture(scope="module")
def idl_dir(tmp_path_factory) -> Path:
    """All .msg files converted to .idl by rosidl-tools' `rosidl translate --use msg2idl`, the
    conversion rosidl_generate_interfaces runs (a subprocess: empy keeps global state)."""
    out = tmp_path_factory.mktemp("idl")
    rosidl = shutil.which("rosidl") or "/usr/bin/rosidl"
    args = [rosidl, "translate", "--to", "idl", "--use", "msg2idl", "-o", str(out), PACKAGE]
    args += [f"{MSG_DIR.parent}:msg/{p.name}" for p in MSG_FILES]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"rosidl translate failed:\n{proc.stdout}\n{proc.stderr}"
    return out


@pytest.mark.parametrize("path", MSG_FILES, ids=lambda p: p.stem)
def test_msg_parses_with_rosidl_and_matches_rust(path: Path, idl_dir: Path):
    spec = parse_message_file(PACKAGE, str(path))
    assert spec.msg_name == path.stem
    fields = adapter_fields(spec)
    assert fields, f"{path.name}: no fields parsed"

    # the .idl that msg2idl made, parsed by rosidl_parser
    rel = Path("msg") / f"{path.stem}.idl"
    assert (idl_dir / rel).is_file(), f"msg2idl wrote no {rel}"
    idl_file = parse_idl_file(idl.IdlLocator(idl_dir, rel))
    messages = idl_file.content.get_elements_of_type(idl.Message)
    assert len(messages) == 1
    message = messages[0]
    assert message.structure.namespaced_type.namespaced_name() == (PACKAGE, "msg", path.stem)
    idl_fields = [(m.name, idl_type_name(m.type)) for m in message.structure.members]
    assert idl_fields == fields, f"{path.name}: .idl and .msg views differ"

    # same names, types and order as the Rust struct
    assert (
        RUST_STRUCTS[path.stem] == fields
    ), f"src/msg.rs struct {path.stem} differs from {path.name}"

    # constants: every Rust constant exists in the .msg with the same type and value
    msg_consts = {c.name: (MSG_ALIASES.get(c.type, c.type), c.value) for c in spec.constants}
    idl_consts = {c.name: c.value for c in message.constants}
    assert idl_consts == {k: v for k, (_, v) in msg_consts.items()}
    for name, want in RUST_CONSTS.get(path.stem, {}).items():
        assert (
            msg_consts.get(name) == want
        ), f"{path.stem}::{name} = {want} but {path.name} says {msg_consts.get(name)}"


def test_diagnostics_structs_match_the_standard_definitions(store):
    """DiagnosticArray and friends, Header and Time mirror the standard ROS 2 types; rosbags
    ships those definitions independently of this repository."""
    for rust_name, ros_name in [
        ("DiagnosticArray", "diagnostic_msgs/msg/DiagnosticArray"),
        ("DiagnosticStatus", "diagnostic_msgs/msg/DiagnosticStatus"),
        ("KeyValue", "diagnostic_msgs/msg/KeyValue"),
        ("Header", "std_msgs/msg/Header"),
        ("Time", "builtin_interfaces/msg/Time"),
    ]:
        consts, fields = store.fielddefs[ros_name]
        expected = []
        for name, (kind, spec) in fields:
            if kind == msgkit.BASE:
                expected.append((name, MSG_ALIASES.get(spec[0], spec[0])))
            elif kind == msgkit.NAME:
                expected.append((name, spec.replace("/msg/", "/")))
            else:
                (inner_kind, inner), _ = spec
                assert inner_kind == msgkit.NAME
                expected.append((name, inner.replace("/msg/", "/") + "[]"))
        assert RUST_STRUCTS[rust_name] == expected, rust_name
        for cname, ctype, cvalue in consts:
            assert RUST_CONSTS[rust_name][cname] == (MSG_ALIASES.get(ctype, ctype), cvalue)


def test_package_xml_and_cmakelists_declare_every_msg():
    pkg = ET.parse(REPO / "msg" / "package.xml").getroot()
    assert pkg.get("format") == "3"
    assert pkg.findtext("name") == PACKAGE
    assert "rosidl_interface_packages" in [e.text for e in pkg.findall("member_of_group")]
    assert "rosidl_default_generators" in [e.text for e in pkg.findall("buildtool_depend")]
    assert "rosidl_default_runtime" in [e.text for e in pkg.findall("exec_depend")]
    depends = {e.text for tag in ("depend", "build_depend") for e in pkg.findall(tag)}

    cmake = (REPO / "msg" / "CMakeLists.txt").read_text(encoding="utf-8")
    assert re.search(r"^project\((\w+)\)", cmake, re.M).group(1) == PACKAGE
    block = re.search(r"rosidl_generate_interfaces\(\$\{PROJECT_NAME\}(.*?)\)", cmake, re.S)
    assert block, "CMakeLists.txt: no rosidl_generate_interfaces(${PROJECT_NAME} ...)"
    listed = re.findall(r'"([^"]+)"', block.group(1))
    assert sorted(listed) == sorted(f"msg/{p.name}" for p in MSG_FILES)
    dep_match = re.search(r"DEPENDENCIES\s+([\w\s]+)", block.group(1))
    cmake_deps = set(dep_match.group(1).split()) if dep_match else set()

    # every package a field refers to is a dependency in both files
    used = set()
    for path in MSG_FILES:
        for f in parse_message_file(PACKAGE, str(path)).fields:
            if f.type.pkg_name and f.type.pkg_name != PACKAGE:
                used.add(f.type.pkg_name)
    assert used == {"std_msgs"}
    assert used <= depends, f"package.xml lacks {used - depends}"
    assert used <= cmake_deps, f"CMakeLists.txt DEPENDENCIES lacks {used - cmake_deps}"
    for dep in used:
        assert f"find_package({dep} REQUIRED)" in cmake


# ---------------------------------------------------------------- CDR


def test_samples_cover_every_type(samples):
    names = [s["name"] for s in samples]
    assert len(names) == len(set(names))
    assert {s["type"] for s in samples} == set(msgkit.ALL_TYPES)
    assert any(len(s["hex"]) > 2 * 40_000 for s in samples), "no large sample"


def _mcap_codecs(typename: str, schema_text: str):
    from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

    return (
        generate_dynamic(typename, schema_text)[typename],
        serialize_dynamic(typename, schema_text)[typename],
    )


def test_rust_bytes_equal_rosbags_and_mcap_ros2(samples, store):
    schemas = {}
    for s in samples:
        typename, ours = s["type"], bytes.fromhex(s["hex"])
        plain = msgkit.plain_from_json(s["value"])
        want = msgkit.canonical(plain, typename, store)

        # rosbags: serialize the same values, and decode our bytes
        theirs = bytes(store.serialize_cdr(msgkit.to_rosbags(plain, typename, store), typename))
        assert theirs == ours, f"{s['name']}: rosbags bytes differ ({len(theirs)} vs {len(ours)})"
        back = store.deserialize_cdr(ours, typename)
        assert msgkit.canonical(back, typename, store) == want, s["name"]

        # mcap_ros2 with a schema text that rosbags generates from the .msg files
        if typename not in schemas:
            text = store.generate_msgdef(typename, ros_version=2)[0]
            schemas[typename] = _mcap_codecs(typename, text)
        decoder, encoder = schemas[typename]
        assert bytes(encoder(plain)) == ours, f"{s['name']}: mcap_ros2 bytes differ"
        assert msgkit.canonical(decoder(ours), typename, store) == want, s["name"]


def test_rust_schema_text_parses_to_the_msg_definitions(samples, store):
    """RosMessage::schema_text() (written into MCAP schemas) means the same types as the .msg
    files for rosbags, and mcap_ros2 decodes our bytes with it."""
    seen = set()
    for s in samples:
        typename = s["type"]
        if typename not in seen:
            seen.add(typename)
            parsed = get_types_from_msg(s["schema"], typename)
            for name, fielddef in parsed.items():
                assert (
                    store.fielddefs[name] == fielddef
                ), f"{typename}: schema text gives {name} = {fielddef}"
            assert s["schema"].count("=" * 80 + "\nMSG: ") == len(parsed) - 1
        decoder, _ = _mcap_codecs(typename, s["schema"])
        plain = msgkit.plain_from_json(s["value"])
        got = msgkit.canonical(decoder(bytes.fromhex(s["hex"])), typename, store)
        assert got == msgkit.canonical(plain, typename, store), s["name"]
    assert seen == set(msgkit.ALL_TYPES)


def test_rosbags_bytes_decode_in_rust(samples, store):
    """The reverse direction: random messages (fixed seed) serialized by rosbags are decoded by
    corrmon::msg::decode; values must match and re-encoding must give the same bytes."""
    rng = np.random.default_rng(20240611)
    cases = []
    for typename in msgkit.ALL_TYPES:
        for _ in range(25):
            plain = msgkit.random_message(rng, typename, store)
            raw = bytes(store.serialize_cdr(msgkit.to_rosbags(plain, typename, store), typename))
            cases.append((typename, plain, raw))
    # the canonical samples too, as rosbags encodes them
    for s in samples:
        plain = msgkit.plain_from_json(s["value"])
        raw = bytes(store.serialize_cdr(msgkit.to_rosbags(plain, s["type"], store), s["type"]))
        cases.append((s["type"], plain, raw))

    stdin = "".join(f"{t} {raw.hex()}\n" for t, _, raw in cases)
    results = msgkit.run_example("decode", stdin=stdin)
    assert len(results) == len(cases)
    for (typename, plain, raw), res in zip(cases, results):
        assert (
            "error" not in res
        ), f"{typename}: Rust could not decode rosbags bytes: {res['error']}"
        assert res["type"] == typename
        got = msgkit.canonical(msgkit.plain_from_json(res["value"]), typename, store)
        assert got == msgkit.canonical(plain, typename, store), typename
        assert res["hex"] == raw.hex(), f"{typename}: Rust re-encoding differs from rosbags bytes"


def test_rust_decoder_reports_bad_bytes_as_errors(samples):
    s = next(x for x in samples if x["name"] == "spectrum_odd_arrays")
    raw = bytes.fromhex(s["hex"])
    bad = [
        raw[: len(raw) - 5],  # truncated inside the last array
        raw[:3],  # shorter than the encapsulation header
        b"\x00\x07\x00\x00" + raw[4:],  # unknown encapsulation
    ]
    stdin = "".join(f"{s['type']} {b.hex()}\n" for b in bad)
    results = msgkit.run_example("decode", stdin=stdin)
    assert len(results) == len(bad)
    assert all("error" in r for r in results), results
    assert "encapsulation" in results[2]["error"]
