"""The controller on the wire (docs/rig.md, Contract 2): message framing and checks, no sockets.

Each message is one msgpack map with string keys (a JSON object is accepted with the same fields,
for debugging; the reply comes in the request's encoding). Every message carries `v`, the
protocol version. Requests:

- `{"v": 2, "type": "reset", "seed": 0}` (optional `"waypoint"`: the active waypoint to resume
  from, for a server restarted mid-run; optional `"token"`: the client's last episode token, which
  lets it replace its own episode in progress); the reply holds the episode's `token`;
- `{"v": 2, "type": "step", "token": "...", "seq": 17, "t": 0.283, "robot": [x, y], "cell": [x, y]}`
  (px, s; optional `"flow_speed"` px/s, `"robot_ok"`, `"cell_ok"`: a missed object's position may
  be null, and is then predicted);
- `{"v": 2, "type": "info"}`.

The token makes one client the owner of an episode: a step without it is refused, and so is
another client's reset while the episode is in progress (until it has been idle for the server's
`claim_after_s`). Anything malformed, of an unknown `v` or `type`, or larger than the limit gets
`{"v": 2, "error": "<one line>"}`. Nothing is ever unpickled: msgpack's extension types are
refused, and the decoder's lengths are capped before it allocates.
"""

from __future__ import annotations

import json
import math

import msgpack

VERSION = 2  # 2: an episode token the client echoes (version 1 had none)
TOKEN_CHARS = 64
MAX_BYTES = 65536  # a step message is ~100 bytes; the info reply is the largest (the config)
TYPES = ("reset", "step", "info")
MSGPACK, JSON = "msgpack", "json"


class ProtocolError(ValueError):
    """A request that cannot be served; the message is the reply's one-line `error`, `code` a
    machine-readable name where a client is expected to act on it ("no_episode": send a reset)."""

    def __init__(self, message: str, code: str | None = None):
        super().__init__(message)
        self.code = code


def _no_ext(code, data):
    raise ProtocolError(f"msgpack extension type {code} is not allowed: a message holds only maps, lists, "
                        "strings, numbers, booleans and nil")


def decode(data: bytes, max_bytes: int = MAX_BYTES) -> tuple[dict, str]:
    """One request's bytes -> (its map, its encoding: "msgpack" or "json"); ProtocolError otherwise."""
    if len(data) > max_bytes:
        raise ProtocolError(f"a message of {len(data)} bytes is not allowed: at most {max_bytes}")
    if data[:1] in (b"{", b" ", b"\n", b"\t"):  # a msgpack map never starts so: it is JSON text
        try:
            msg = json.loads(data.decode("utf-8"), parse_constant=_no_constant)
        except ProtocolError:
            raise
        except (ValueError, UnicodeDecodeError) as e:
            raise ProtocolError(f"the message is not valid JSON: {type(e).__name__} at {_where(e)}") from None
        fmt = JSON
    else:
        try:
            msg = msgpack.unpackb(data, raw=False, strict_map_key=True, ext_hook=_no_ext, use_list=True,
                                  max_str_len=max_bytes, max_bin_len=0, max_array_len=1024, max_map_len=64,
                                  max_ext_len=max_bytes)  # an extension reaches _no_ext, which refuses it by name
        except ProtocolError:
            raise
        except Exception as e:  # noqa: BLE001 - whatever msgpack says of foreign bytes
            raise ProtocolError(f"the message is not one msgpack map: {type(e).__name__}") from None
        fmt = MSGPACK
    if not isinstance(msg, dict):
        raise ProtocolError(f"a message must be a map with string keys, not a {type(msg).__name__}")
    return msg, fmt


def _no_constant(name: str):
    raise ProtocolError(f"{name} is not allowed in a message: every number must be finite")


def _where(e: Exception) -> str:
    return f"char {e.pos}" if hasattr(e, "pos") else "its start"


def encode(msg: dict, fmt: str = MSGPACK) -> bytes:
    """A map -> bytes in `fmt` (msgpack, or JSON for a JSON request)."""
    if fmt == JSON:
        return json.dumps(msg, allow_nan=False, separators=(",", ":")).encode()
    return msgpack.packb(msg, use_bin_type=True)


def error(message: str, code: str | None = None) -> dict:
    return {"v": VERSION, "error": message, **({"code": code} if code else {})}


def _number(msg: dict, key: str, *, required: bool = True, low: float | None = None):
    if key not in msg:
        if required:
            raise ProtocolError(f"a {msg['type']} message needs {key!r}")
        return None
    v = msg[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ProtocolError(f"{key}={_show(v)} is not allowed: must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise ProtocolError(f"{key}={v} is not allowed: must be finite")
    if low is not None and v < low:
        raise ProtocolError(f"{key}={v:g} is not allowed: must be >= {low:g}")
    return v


def _integer(msg: dict, key: str, *, required: bool = True, low: int = 0):
    if key not in msg:
        if required:
            raise ProtocolError(f"a {msg['type']} message needs {key!r}")
        return None
    v = msg[key]
    if isinstance(v, bool) or not isinstance(v, int) or not low <= v < 2 ** 63:
        raise ProtocolError(f"{key}={_show(v)} is not allowed: must be an integer >= {low}")
    return int(v)


def _flag(msg: dict, key: str) -> bool:
    v = msg.get(key, True)
    if not isinstance(v, bool):
        raise ProtocolError(f"{key}={_show(v)} is not allowed: must be true or false")
    return v


def _point(msg: dict, key: str, seen: bool):
    """An (x, y) position in px; None for an object reported missed with no position."""
    if key not in msg:
        raise ProtocolError(f"a step message needs {key!r} ([x, y] in px)")
    v = msg[key]
    if v is None and not seen:
        return None
    if not isinstance(v, list) or len(v) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
        raise ProtocolError(f"{key}={_show(v)} is not allowed: must be [x, y], two numbers in px"
                            + ("" if seen else f", or null with {key}_ok false"))
    x, y = float(v[0]), float(v[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ProtocolError(f"{key}=[{x}, {y}] is not allowed: a position must be finite (send {key}_ok false "
                            "and null for a missed object)")
    return x, y


def _token(msg: dict, *, required: bool):
    """The episode token a client echoes (the reset reply's), or None where optional and absent."""
    if "token" not in msg or (msg["token"] is None and not required):
        if required:
            raise ProtocolError(f"a {msg['type']} message needs 'token': the token of its episode's reset reply",
                                "no_token")
        return None
    v = msg["token"]
    if not isinstance(v, str) or not 0 < len(v) <= TOKEN_CHARS:
        raise ProtocolError(f"token={_show(v)} is not allowed: must be the string of the reset reply's token")
    return v


def _show(v) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def parse(msg: dict) -> dict:
    """A decoded request, checked: the same map with its fields typed (floats, ints, tuples)."""
    if "v" not in msg:
        raise ProtocolError(f"a message needs 'v', the protocol version ({VERSION})")
    if msg["v"] != VERSION or isinstance(msg["v"], bool):
        raise ProtocolError(f"v={_show(msg['v'])} is not allowed: this server speaks protocol version {VERSION}")
    kind = msg.get("type")
    if kind not in TYPES:
        raise ProtocolError(f"type={_show(kind)} is not allowed: must be one of {', '.join(TYPES)}")
    if kind == "info":
        return {"type": kind}
    if kind == "reset":
        out = {"type": kind, "seed": _integer(msg, "seed"), "token": _token(msg, required=False)}
        if msg.get("waypoint") is not None:
            out["waypoint"] = _integer(msg, "waypoint")
        return out
    robot_ok, cell_ok = _flag(msg, "robot_ok"), _flag(msg, "cell_ok")
    return {"type": kind, "token": _token(msg, required=True), "seq": _integer(msg, "seq"), "t": _number(msg, "t", low=0.0),
            "robot": _point(msg, "robot", robot_ok), "cell": _point(msg, "cell", cell_ok),
            "robot_ok": robot_ok, "cell_ok": cell_ok, "flow_speed": _number(msg, "flow_speed", required=False)}
