"""Shared helpers of the Python cross-checks: paths, the Rust sample tool, rosbags conversions.

Values travel in three shapes:
- *plain*: nested dicts / lists / Python scalars (floats may be NaN or infinite);
- *JSON*: plain, but a non-finite float is ``{"float": "nan" | "inf" | "-inf"}``
  (what ``examples/msg_samples.rs`` prints);
- *canonical*: plain with every float replaced by ``float.hex()``, so that equality is exact
  (``-0.0`` differs from ``0.0``, NaN equals NaN), driven by the field types of a typestore.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

REPO = Path(__file__).resolve().parents[2]
MSG_DIR = REPO / "msg" / "msg"
PACKAGE = "corrmon_msgs"

# The message types that src/msg.rs mirrors; DiagnosticArray comes from rosbags' own store.
CORRMON_TYPES = [f"{PACKAGE}/msg/{p.stem}" for p in sorted(MSG_DIR.glob("*.msg"))]
ALL_TYPES = CORRMON_TYPES + ["diagnostic_msgs/msg/DiagnosticArray"]

NUMPY_DTYPES = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}
FLOAT_TYPES = {"float32", "float64"}
INT_RANGES = {
    # ROS 2 `byte` is an unsigned octet, but rosbags packs it as a signed int8; values up to
    # 127 have the same wire byte in both views (the Rust side uses u8).
    "byte": (0, 2**7 - 1),
    "char": (0, 2**8 - 1),
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}

# Nodetype values of rosbags.typesys (BASE=1, NAME=2, ARRAY=3, SEQUENCE=4).
BASE, NAME, ARRAY, SEQUENCE = 1, 2, 3, 4

CARGO_EXAMPLE = ["cargo", "run", "--release", "--quiet", "--example", "msg_samples", "--"]


def msg_texts() -> dict[str, str]:
    """``{type name: .msg text}`` for every file of msg/msg."""
    return {
        f"{PACKAGE}/msg/{p.stem}": p.read_text(encoding="utf-8")
        for p in sorted(MSG_DIR.glob("*.msg"))
    }


def make_typestore() -> Typestore:
    """rosbags' ROS 2 Humble store (std_msgs, builtin_interfaces, diagnostic_msgs) plus our
    types parsed by rosbags from the .msg files themselves (not from any Rust text)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in msg_texts().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def run_example(*args: str, stdin: str | None = None) -> list[dict]:
    """Runs ``examples/msg_samples.rs`` through cargo and returns its JSON lines."""
    proc = subprocess.run(
        CARGO_EXAMPLE + list(args),
        cwd=REPO,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "CARGO_TERM_COLOR": "never"},
    )
    assert proc.returncode == 0, f"msg_samples {args} failed ({proc.returncode}):\n{proc.stderr}"
    return [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]


# ---------------------------------------------------------------- JSON <-> plain


def plain_from_json(value):
    if isinstance(value, dict):
        if set(value) == {"float"}:
            return float(value["float"])
        return {k: plain_from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain_from_json(v) for v in value]
    return value


def json_from_plain(value):
    if isinstance(value, dict):
        return {k: json_from_plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_from_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return {"float": "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")}
    return value


# ---------------------------------------------------------------- typed walks


def _get(obj, name):
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def _canon_base(value, base: str):
    if base in FLOAT_TYPES:
        assert isinstance(value, (float, int, np.floating)) and not isinstance(
            value, bool
        ), f"expected a {base}, got {value!r}"
        return float(value).hex()
    if base in INT_RANGES:
        assert isinstance(value, (int, np.integer)) and not isinstance(
            value, bool
        ), f"expected a {base}, got {value!r}"
        return int(value)
    if base == "bool":
        assert isinstance(value, (bool, np.bool_)), f"expected a bool, got {value!r}"
        return bool(value)
    if base in ("string", "wstring"):
        assert isinstance(value, str), f"expected a string, got {value!r}"
        return value
    raise AssertionError(f"unsupported base type {base}")


def _canon_field(value, node, store: Typestore):
    kind, spec = node
    if kind == BASE:
        return _canon_base(value, spec[0])
    if kind == NAME:
        return canonical(value, spec, store)
    if kind in (ARRAY, SEQUENCE):
        inner, _size = spec
        if isinstance(value, (bytes, bytearray)):
            value = list(value)
        if inner[0] == BASE and inner[1][0] in NUMPY_DTYPES:
            # numeric arrays compare as their exact little-endian bytes (NaN, -0.0 included)
            dtype = np.dtype(NUMPY_DTYPES[inner[1][0]]).newbyteorder("<")
            arr = np.asarray(value)
            assert arr.ndim == 1, f"expected a 1-d array of {inner[1][0]}, got {value!r}"
            if dtype.kind in "iu":
                assert (
                    arr.size == 0 or arr.dtype.kind in "iub"
                ), f"expected integers, got {arr.dtype}"
                assert arr.size == 0 or (
                    arr.min() >= np.iinfo(dtype).min and arr.max() <= np.iinfo(dtype).max
                )
            return ("array", dtype.str, arr.astype(dtype).tobytes())
        return [_canon_field(v, inner, store) for v in value]
    raise AssertionError(f"unsupported node {node}")


def canonical(obj, typename: str, store: Typestore) -> dict:
    """Typed canonical form of a message given as a plain dict or as any object with the
    fields as attributes (rosbags or mcap_ros2 messages); every field must be present."""
    _consts, fields = store.fielddefs[typename]
    if isinstance(obj, dict):
        names = [name for name, _ in fields]
        assert sorted(obj) == sorted(names), f"{typename}: fields {sorted(obj)} != {sorted(names)}"
    return {name: _canon_field(_get(obj, name), node, store) for name, node in fields}


def _rosbags_field(value, node, store: Typestore):
    kind, spec = node
    if kind == BASE:
        base = spec[0]
        if base in FLOAT_TYPES:
            return float(value)
        return value
    if kind == NAME:
        return to_rosbags(value, spec, store)
    inner_kind, inner_spec = spec[0]
    if inner_kind == BASE and inner_spec[0] in NUMPY_DTYPES:
        return np.array(value, dtype=NUMPY_DTYPES[inner_spec[0]])
    return [_rosbags_field(v, spec[0], store) for v in value]


def to_rosbags(plain: dict, typename: str, store: Typestore):
    """Builds a rosbags message object from a plain dict."""
    _consts, fields = store.fielddefs[typename]
    kwargs = {name: _rosbags_field(plain[name], node, store) for name, node in fields}
    return store.types[typename](**kwargs)


# ---------------------------------------------------------------- random messages


def _random_string(rng: np.random.Generator) -> str:
    alphabet = 'abcXYZ019 _-/.:"\\\n\tüéλ北京🚆—'
    n = int(rng.choice([0, 1, 2, 3, 4, 5, 7, 8, 13]))
    return "".join(alphabet[int(i)] for i in rng.integers(0, len(alphabet), n))


def _random_float(rng: np.random.Generator, base: str) -> float:
    special = [math.nan, math.inf, -math.inf, 0.0, -0.0]
    if rng.random() < 0.15:
        return special[int(rng.integers(0, len(special)))]
    x = float(rng.normal() * 10.0 ** int(rng.integers(-6, 7)))
    return float(np.float32(x)) if base == "float32" else x


def _random_field(rng, node, store):
    kind, spec = node
    if kind == BASE:
        base = spec[0]
        if base in FLOAT_TYPES:
            return _random_float(rng, base)
        if base in INT_RANGES:
            lo, hi = INT_RANGES[base]
            pick = rng.random()
            if pick < 0.2:
                return lo
            if pick < 0.4:
                return hi
            return int(rng.integers(lo, hi, endpoint=True, dtype=np.int64 if lo < 0 else np.uint64))
        if base == "bool":
            return bool(rng.random() < 0.5)
        return _random_string(rng)
    if kind == NAME:
        return random_message(rng, spec, store)
    n = int(rng.choice([0, 1, 2, 3, 5, 8, 17, 1000]))
    if spec[0][0] == NAME:
        n = min(n, 4)
    return [_random_field(rng, spec[0], store) for _ in range(n)]


def random_message(rng: np.random.Generator, typename: str, store: Typestore) -> dict:
    """A plain dict with random values of every field, special floats and odd lengths included."""
    _consts, fields = store.fielddefs[typename]
    return {name: _random_field(rng, node, store) for name, node in fields}


def corrmon_binary(dest_dir: Path) -> Path:
    """Builds `corrmon` (release, as the other tests run it) and copies the binary into
    `dest_dir`, so that a later build of another checkout into a shared target directory cannot
    swap it under a running test. With CORRMON_BIN set, that binary is copied instead (a
    build made beforehand). Caveat, as for `cargo run`: with a CARGO_TARGET_DIR shared by
    several checkouts, `target/release/corrmon` is whichever checkout linked it last."""
    dest = Path(dest_dir) / "corrmon"
    given = os.environ.get("CORRMON_BIN")
    if given:
        dest.write_bytes(Path(given).read_bytes())
        dest.chmod(0o755)
        return dest
    proc = subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "corrmon", "--message-format=json"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=1800,
        env={**os.environ, "CARGO_TERM_COLOR": "never"},
    )
    assert proc.returncode == 0, f"cargo build --bin corrmon failed:\n{proc.stderr}"
    exes = [
        json.loads(line)["executable"]
        for line in proc.stdout.splitlines()
        if line.startswith("{") and '"executable":"' in line
    ]
    exes = [e for e in exes if e and Path(e).name == "corrmon"]
    assert exes, f"cargo named no corrmon executable:\n{proc.stdout[-2000:]}"
    dest.write_bytes(Path(exes[-1]).read_bytes())
    dest.chmod(0o755)
    return dest
